#pragma once
// Test-only PNG helpers (png_direct_test.cc, fuzz/fuzz_png.cc): encode pixels with libpng's
// own writer under any layout, filter and IDAT split, and recompute chunk CRCs after a
// deliberate change so that a test reaches the decoders' later checks.
#include <png.h>
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace startrail::testing_util {

struct PngSpec {
  std::uint32_t width = 0, height = 0;
  int bit_depth = 8;
  int colour_type = PNG_COLOR_TYPE_GRAY;
  int filters = PNG_ALL_FILTERS;  // PNG_FILTER_NONE ... PNG_FILTER_PAETH, or a mask of them
  int level = 6;                  // zlib level
  std::size_t idat_size = 8192;   // bytes per IDAT chunk (libpng's compression buffer)
  bool interlaced = false;
};

// The samples, row-major, `channels` per pixel, 16-bit ones as native uint16 pairs of bytes.
inline std::vector<std::uint8_t> encode_png(const PngSpec& spec,
                                            const std::vector<std::uint8_t>& samples) {
  struct Sink {
    std::vector<std::uint8_t> bytes;
    std::string error;
    std::vector<png_bytep> rows;  // here, not on the stack: it lives across the setjmp
  } sink;
  png_structp png = png_create_write_struct(
      PNG_LIBPNG_VER_STRING, &sink,
      [](png_structp p, png_const_charp msg) {
        static_cast<Sink*>(png_get_error_ptr(p))->error = msg;
        png_longjmp(p, 1);
      },
      nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return {};
  }
  png_set_write_fn(
      png, &sink,
      [](png_structp p, png_bytep data, png_size_t n) {
        auto* s = static_cast<Sink*>(png_get_io_ptr(p));
        s->bytes.insert(s->bytes.end(), data, data + n);
      },
      nullptr);
  png_set_IHDR(png, info, spec.width, spec.height, spec.bit_depth, spec.colour_type,
               spec.interlaced ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, spec.level);
  png_set_compression_buffer_size(png, spec.idat_size);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, spec.filters);
  if (spec.colour_type == PNG_COLOR_TYPE_PALETTE) {
    std::vector<png_color> palette(256);
    for (int i = 0; i < 256; ++i)
      palette[i] = {static_cast<png_byte>(i), static_cast<png_byte>(255 - i),
                    static_cast<png_byte>(i / 2)};
    png_set_PLTE(png, info, palette.data(), 256);
  }
  png_write_info(png, info);
  if (spec.bit_depth == 16) png_set_swap(png);
  const std::size_t rowbytes = png_get_rowbytes(png, info);
  sink.rows.resize(spec.height);
  for (std::uint32_t y = 0; y < spec.height; ++y)
    sink.rows[y] = const_cast<png_bytep>(samples.data()) + y * rowbytes;
  png_write_image(png, sink.rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return sink.bytes;
}

// Every chunk's CRC made right again (chunks are walked by their lengths; it stops at the
// first length that runs past the end). Returns the number of chunks walked.
inline int refresh_png_crcs(std::vector<std::uint8_t>& b) {
  std::size_t pos = 8;
  int chunks = 0;
  while (b.size() >= 12 && pos <= b.size() - 12) {
    const std::uint32_t len = (std::uint32_t{b[pos]} << 24) | (std::uint32_t{b[pos + 1]} << 16) |
                              (std::uint32_t{b[pos + 2]} << 8) | b[pos + 3];
    if (len > b.size() - pos - 12) break;
    const auto crc =
        static_cast<std::uint32_t>(crc32(0, b.data() + pos + 4, static_cast<uInt>(len + 4)));
    for (int k = 0; k < 4; ++k)
      b[pos + 8 + len + k] = static_cast<std::uint8_t>(crc >> (24 - 8 * k));
    pos += std::size_t{len} + 12;
    ++chunks;
  }
  return chunks;
}

// A chunk (type and data) inserted at byte offset `at` (a chunk boundary), CRC included.
inline void insert_png_chunk(std::vector<std::uint8_t>& b, std::size_t at, const char* type,
                             const std::vector<std::uint8_t>& data) {
  std::vector<std::uint8_t> c(12 + data.size());
  const auto len = static_cast<std::uint32_t>(data.size());
  for (int k = 0; k < 4; ++k) c[k] = static_cast<std::uint8_t>(len >> (24 - 8 * k));
  std::memcpy(c.data() + 4, type, 4);
  if (!data.empty()) std::memcpy(c.data() + 8, data.data(), data.size());
  const auto crc =
      static_cast<std::uint32_t>(crc32(0, c.data() + 4, static_cast<uInt>(data.size() + 4)));
  for (int k = 0; k < 4; ++k)
    c[8 + data.size() + k] = static_cast<std::uint8_t>(crc >> (24 - 8 * k));
  b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), c.begin(), c.end());
}

}  // namespace startrail::testing_util
