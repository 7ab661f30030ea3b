// PNG reading and writing with libpng. libpng reports errors by longjmp: every function that
// calls setjmp below keeps all its C++ objects alive across the jump (they are declared
// before setjmp and live in the caller), and the error callbacks only copy the message, so
// no C++ destructor is ever skipped.
#include <fmt/format.h>
#include <png.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <cstring>

#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"
#include "startrail/image/png_direct.h"
#include "startrail/image/render_png.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {

struct PngErrorState {
  char message[256] = {0};
};

extern "C" void png_error_cb(png_structp png, png_const_charp msg) {
  auto* st = static_cast<PngErrorState*>(png_get_error_ptr(png));
  if (st) std::snprintf(st->message, sizeof st->message, "%s", msg ? msg : "libpng error");
  png_longjmp(png, 1);
}
extern "C" void png_warning_cb(png_structp, png_const_charp) {}

struct PngReadState {
  PngErrorState err;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
  std::size_t pos = 0;
  // Output: decoded rows, `channels` samples of `bytes` bytes each.
  std::uint32_t width = 0, height = 0;
  int channels = 0;
  int bit_depth = 0;
  bool too_large = false;
  bool unsupported = false;          // channels / bit depth not 1..4 / 8 or 16
  bool interlaced = false;           // rows in `pixels`, converted after decoding
  std::vector<std::uint8_t> pixels;  // interlaced images only: all decoded rows
  std::vector<png_bytep> rows;
  std::vector<std::uint8_t> row;  // non-interlaced: one decoded row, converted at once
  Image image;                    // the result (non-interlaced: filled while decoding)
};

extern "C" void png_read_cb(png_structp png, png_bytep out, png_size_t n) {
  auto* st = static_cast<PngReadState*>(png_get_io_ptr(png));
  if (n > st->size - st->pos) png_error(png, "file is truncated (unexpected end of data)");
  std::memcpy(out, st->data + st->pos, n);
  st->pos += n;
}

// Returns false with st->err.message set on a libpng error.
bool decode_png(PngReadState* st) {
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &st->err, png_error_cb, png_warning_cb);
  if (!png) {
    std::snprintf(st->err.message, sizeof st->err.message, "out of memory");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    std::snprintf(st->err.message, sizeof st->err.message, "out of memory");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, st, png_read_cb);
  png_set_user_limits(png, kMaxImageSide, kMaxImageSide);
  png_read_info(png, info);
  st->width = png_get_image_width(png, info);
  st->height = png_get_image_height(png, info);
  if (static_cast<unsigned long long>(st->width) * st->height > kMaxImagePixels) {
    st->too_large = true;
    png_destroy_read_struct(&png, &info, nullptr);
    return true;
  }
  const int color = png_get_color_type(png, info);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(png, info) < 8) {
    png_set_expand_gray_1_2_4_to_8(png);
  }
  png_set_strip_alpha(png);
  if (png_get_bit_depth(png, info) == 16) png_set_swap(png);  // native little-endian
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  st->channels = png_get_channels(png, info);
  st->bit_depth = png_get_bit_depth(png, info);
  if (st->channels < 1 || st->channels > 4 || (st->bit_depth != 8 && st->bit_depth != 16)) {
    st->unsupported = true;
    png_destroy_read_struct(&png, &info, nullptr);
    return true;
  }
  const std::size_t rowbytes = png_get_rowbytes(png, info);
  st->interlaced = png_get_interlace_type(png, info) != PNG_INTERLACE_NONE;
  if (st->interlaced) {  // the passes need all rows at once
    st->pixels.resize(rowbytes * st->height);
    st->rows.resize(st->height);
    for (std::uint32_t y = 0; y < st->height; ++y) st->rows[y] = st->pixels.data() + y * rowbytes;
    png_read_image(png, st->rows.data());
  } else {  // row by row straight into the image: no frame-sized intermediate buffer
    st->image = Image(static_cast<int>(st->width), static_cast<int>(st->height), kUninitialized);
    st->row.resize(rowbytes);
    for (std::uint32_t y = 0; y < st->height; ++y) {
      png_read_row(png, st->row.data(), nullptr);
      detail::convert_png_row(st->row.data(), st->channels, st->channels >= 3, st->bit_depth, false,
                              st->width,
                              st->image.data.data() + static_cast<std::size_t>(y) * st->width);
    }
  }
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

struct PngWriteState {
  PngErrorState err;
  std::FILE* file = nullptr;
  std::uint32_t width = 0, height = 0;
  int bit_depth = 8;
  int color_type = PNG_COLOR_TYPE_GRAY;
  int compression_level = 6;       // zlib level
  int filter = 0;                  // PNG_FILTER_* mask; 0 = libpng's default (adaptive)
  int strategy = -1;               // zlib strategy; -1 = libpng's default
  std::vector<png_color> palette;  // PNG_COLOR_TYPE_PALETTE only
  std::vector<png_bytep> rows;     // rows of the encoded samples (16-bit in native order)
};

bool encode_png(PngWriteState* st) {
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, &st->err, png_error_cb, png_warning_cb);
  if (!png) {
    std::snprintf(st->err.message, sizeof st->err.message, "out of memory");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    std::snprintf(st->err.message, sizeof st->err.message, "out of memory");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, st->file);
  png_set_IHDR(png, info, st->width, st->height, st->bit_depth, st->color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, st->compression_level);
  if (st->filter != 0) png_set_filter(png, PNG_FILTER_TYPE_BASE, st->filter);
  if (st->strategy >= 0) png_set_compression_strategy(png, st->strategy);
  if (!st->palette.empty())
    png_set_PLTE(png, info, st->palette.data(), static_cast<int>(st->palette.size()));
  png_write_info(png, info);
  if (st->bit_depth == 16) png_set_swap(png);
  png_write_image(png, st->rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

void write_png_file(const fs::path& path, PngWriteState& st) {
  AtomicFile out(path);
  st.file = std::fopen(out.path().c_str(), "wb");
  if (!st.file) {
    throw Error(
        fmt::format("cannot open '{}' for writing: {}", out.path().string(), std::strerror(errno)));
  }
  const bool ok = encode_png(&st);
  const bool write_failed = std::ferror(st.file) != 0;
  const bool close_failed = std::fclose(st.file) != 0;
  st.file = nullptr;
  if (!ok) throw Error(fmt::format("cannot write PNG '{}': {}", path.string(), st.err.message));
  if (write_failed || close_failed) {
    throw Error(fmt::format("write error on '{}'", path.string()));
  }
  out.commit();
}

}  // namespace

namespace detail {

Image read_png(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  Image image;
  if (read_png_direct(bytes, image)) return image;
  return read_png_libpng(path, bytes);
}

Image read_png_libpng(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  PngReadState st;
  st.data = bytes.data();
  st.size = bytes.size();
  if (!decode_png(&st)) {
    throw Error(fmt::format("cannot read PNG '{}': {}", path.string(), st.err.message));
  }
  if (st.too_large) check_image_size(path, st.width, st.height);
  check_image_size(path, st.width, st.height);
  if (st.unsupported) {
    throw Error(fmt::format("cannot read PNG '{}': unsupported layout ({} channels, {} bits)",
                            path.string(), st.channels, st.bit_depth));
  }
  if (st.interlaced) {
    st.image = Image(static_cast<int>(st.width), static_cast<int>(st.height), kUninitialized);
    for (std::uint32_t y = 0; y < st.height; ++y)
      convert_png_row(st.rows[y], st.channels, st.channels >= 3, st.bit_depth, false, st.width,
                      st.image.data.data() + static_cast<std::size_t>(y) * st.width);
  }
  Image image = std::move(st.image);
  image.info.bit_depth = st.bit_depth;
  image.info.saturation = st.bit_depth == 16 ? 65535.0 : 255.0;
  return image;
}

}  // namespace detail

void write_png(const fs::path& path, const Image& image, int bit_depth, double scale) {
  if (bit_depth != 8 && bit_depth != 16) {
    throw Error(fmt::format("cannot write '{}': PNG bit depth must be 8 or 16, got {}",
                            path.string(), bit_depth));
  }
  if (image.empty() || image.width < 1 || image.height < 1 ||
      image.data.size() !=
          static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    throw Error(
        fmt::format("cannot write '{}': the image is empty or inconsistent ({} x {}, "
                    "{} values)",
                    path.string(), image.width, image.height, image.data.size()));
  }
  if (!std::isfinite(scale)) {
    throw Error(fmt::format("cannot write '{}': scale {} is not finite", path.string(), scale));
  }
  const std::size_t w = static_cast<std::size_t>(image.width);
  const std::size_t h = static_cast<std::size_t>(image.height);
  const double maxv = bit_depth == 16 ? 65535.0 : 255.0;
  const std::size_t bytes_per = bit_depth == 16 ? 2 : 1;
  std::vector<std::uint8_t> buf(w * h * bytes_per);
  for (std::size_t i = 0; i < w * h; ++i) {
    const float v = image.data[i];
    if (std::isnan(v)) {
      throw Error(
          fmt::format("cannot write '{}': pixel (x={}, y={}) is NaN", path.string(), i % w, i / w));
    }
    double s = static_cast<double>(v) * scale;
    s = s <= 0.0 ? 0.0 : (s >= maxv ? maxv : s);
    const long q = std::lround(s);
    if (bit_depth == 16) {
      const auto u = static_cast<std::uint16_t>(q);
      std::memcpy(buf.data() + 2 * i, &u, 2);
    } else {
      buf[i] = static_cast<std::uint8_t>(q);
    }
  }
  PngWriteState st;
  st.width = static_cast<std::uint32_t>(w);
  st.height = static_cast<std::uint32_t>(h);
  st.bit_depth = bit_depth;
  st.color_type = PNG_COLOR_TYPE_GRAY;
  st.rows.resize(h);
  for (std::size_t y = 0; y < h; ++y) st.rows[y] = buf.data() + y * w * bytes_per;
  write_png_file(path, st);
}

namespace {

// The picture as palette indices if it has at most 256 colours (a grey stretch with a few
// marker colours usually has): a third of the bytes to filter and compress. Grey pixels are
// looked up in a table, the few colours in a short list.
bool to_palette(const RgbImage& image, std::vector<std::uint8_t>& index,
                std::vector<png_color>& palette) {
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height;
  index.resize(n);
  palette.clear();
  int grey_index[256];
  std::fill(grey_index, grey_index + 256, -1);
  const std::uint8_t* p = image.rgb.data();
  for (std::size_t i = 0; i < n; ++i, p += 3) {
    int k = -1;
    if (p[0] == p[1] && p[1] == p[2]) {
      k = grey_index[p[0]];
      if (k < 0) {
        if (palette.size() == 256) return false;
        k = grey_index[p[0]] = static_cast<int>(palette.size());
        palette.push_back({p[0], p[0], p[0]});
      }
    } else {
      for (std::size_t c = 0; c < palette.size(); ++c)
        if (palette[c].red == p[0] && palette[c].green == p[1] && palette[c].blue == p[2]) {
          k = static_cast<int>(c);
          break;
        }
      if (k < 0) {
        if (palette.size() == 256) return false;
        k = static_cast<int>(palette.size());
        palette.push_back({p[0], p[1], p[2]});
      }
    }
    index[i] = static_cast<std::uint8_t>(k);
  }
  return true;
}

}  // namespace

void write_png_rgb(const fs::path& path, const RgbImage& image) {
  if (image.width < 1 || image.height < 1 ||
      image.rgb.size() !=
          3 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    throw Error(
        fmt::format("cannot write '{}': RGB image is empty or inconsistent ({} x {}, "
                    "{} bytes)",
                    path.string(), image.width, image.height, image.rgb.size()));
  }
  PngWriteState st;
  st.width = static_cast<std::uint32_t>(image.width);
  st.height = static_cast<std::uint32_t>(image.height);
  st.bit_depth = 8;
  // Pictures for looking at, written for speed: an 8-bit palette image when the picture has
  // at most 256 colours (else RGB), zlib level 1 with run-length matching only (Z_RLE), no
  // row filter. Measured on a 1024² star-frame overlay (bench_image BM_WritePngRgb1024, CPU
  // time, one run): RGB, level 6, libpng's adaptive filters 400 ms, 1.30 MB (the first
  // version); RGB, level 1, Sub 38 ms, 1.39 MB; palette, level 1, Sub 21 ms, 717 kB;
  // palette, Z_RLE, no filter 10.7 ms, 594 kB (this); palette stored (level 0) 3.3 ms, 1.05 MB.
  std::vector<std::uint8_t> index;
  const bool indexed = to_palette(image, index, st.palette);
  if (!indexed) st.palette.clear();
  st.color_type = indexed ? PNG_COLOR_TYPE_PALETTE : PNG_COLOR_TYPE_RGB;
  st.compression_level = 1;
  st.strategy = Z_RLE;
  st.filter = PNG_FILTER_NONE;
  const std::size_t row_bytes = (indexed ? 1u : 3u) * st.width;
  auto* base = indexed ? index.data() : const_cast<std::uint8_t*>(image.rgb.data());
  st.rows.resize(st.height);
  for (std::size_t y = 0; y < st.height; ++y) st.rows[y] = base + y * row_bytes;
  write_png_file(path, st);
}

}  // namespace startrail
