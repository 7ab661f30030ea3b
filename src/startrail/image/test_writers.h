#pragma once
// Independent writers used by the image tests to make TIFF, JPEG and PNM files with the
// libraries themselves (not with startrail's code).
#include <tiffio.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>
// jpeglib.h needs FILE and size_t first.
#include <jpeglib.h>

namespace startrail::testing_util {

struct TiffSpec {
  int width = 0, height = 0;
  int spp = 1;
  int bps = 8;
  int sample_format = SAMPLEFORMAT_UINT;
  int photometric = PHOTOMETRIC_MINISBLACK;
  int planar = PLANARCONFIG_CONTIG;
  int compression = COMPRESSION_NONE;
  int tile = 0;             // tile side (multiple of 16), 0 = strips
  int rows_per_strip = 0;   // 0 = libtiff's default
  int orientation = 0;      // 0 = no Orientation tag
  bool big_endian = false;  // "MM" byte order (libtiff swaps the samples as it writes)
};

// `samples` are raw native-endian bytes: contig = pixel-interleaved rows, separate = planes
// one after another.
inline bool write_tiff(const std::filesystem::path& path, const TiffSpec& s,
                       const std::vector<std::uint8_t>& samples) {
  TIFF* t = TIFFOpen(path.c_str(), s.big_endian ? "wb" : "wl");
  if (!t) return false;
  TIFFSetField(t, TIFFTAG_IMAGEWIDTH, static_cast<std::uint32_t>(s.width));
  TIFFSetField(t, TIFFTAG_IMAGELENGTH, static_cast<std::uint32_t>(s.height));
  TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, static_cast<std::uint16_t>(s.spp));
  TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, static_cast<std::uint16_t>(s.bps));
  TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, static_cast<std::uint16_t>(s.sample_format));
  TIFFSetField(t, TIFFTAG_PHOTOMETRIC, static_cast<std::uint16_t>(s.photometric));
  TIFFSetField(t, TIFFTAG_PLANARCONFIG, static_cast<std::uint16_t>(s.planar));
  TIFFSetField(t, TIFFTAG_COMPRESSION, static_cast<std::uint16_t>(s.compression));
  if (s.orientation) {
    TIFFSetField(t, TIFFTAG_ORIENTATION, static_cast<std::uint16_t>(s.orientation));
  }
  if (s.spp == 2 || s.spp == 4) {
    std::uint16_t extra = EXTRASAMPLE_UNASSALPHA;
    TIFFSetField(t, TIFFTAG_EXTRASAMPLES, 1, &extra);
  }
  const std::size_t bytes = static_cast<std::size_t>(s.bps / 8);
  const bool sep = s.planar == PLANARCONFIG_SEPARATE;
  const std::size_t px = sep ? 1 : static_cast<std::size_t>(s.spp);
  const std::size_t W = static_cast<std::size_t>(s.width), H = static_cast<std::size_t>(s.height);
  const int planes = sep ? s.spp : 1;
  bool ok = true;
  if (s.tile > 0) {
    TIFFSetField(t, TIFFTAG_TILEWIDTH, static_cast<std::uint32_t>(s.tile));
    TIFFSetField(t, TIFFTAG_TILELENGTH, static_cast<std::uint32_t>(s.tile));
    std::vector<std::uint8_t> tile(static_cast<std::size_t>(s.tile) * s.tile * px * bytes);
    for (int p = 0; p < planes; ++p) {
      const std::uint8_t* plane = samples.data() + static_cast<std::size_t>(p) * W * H * px * bytes;
      for (int ty = 0; ty < s.height; ty += s.tile) {
        for (int tx = 0; tx < s.width; tx += s.tile) {
          std::fill(tile.begin(), tile.end(), 0);
          for (int r = 0; r < s.tile && ty + r < s.height; ++r) {
            for (int c = 0; c < s.tile && tx + c < s.width; ++c) {
              std::memcpy(tile.data() + (static_cast<std::size_t>(r) * s.tile + c) * px * bytes,
                          plane + ((ty + r) * W + (tx + c)) * px * bytes, px * bytes);
            }
          }
          ok = ok &&
               TIFFWriteTile(t, tile.data(), static_cast<std::uint32_t>(tx),
                             static_cast<std::uint32_t>(ty), 0, static_cast<std::uint16_t>(p)) >= 0;
        }
      }
    }
  } else {
    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP,
                 s.rows_per_strip > 0 ? static_cast<std::uint32_t>(s.rows_per_strip)
                                      : TIFFDefaultStripSize(t, 0));
    std::vector<std::uint8_t> row(W * px * bytes);
    for (int p = 0; p < planes; ++p) {
      for (int y = 0; y < s.height; ++y) {
        std::memcpy(row.data(),
                    samples.data() + (static_cast<std::size_t>(p) * H + y) * W * px * bytes,
                    row.size());
        ok = ok && TIFFWriteScanline(t, row.data(), static_cast<std::uint32_t>(y),
                                     static_cast<std::uint16_t>(p)) >= 0;
      }
    }
  }
  TIFFClose(t);
  return ok;
}

template <typename T>
std::vector<std::uint8_t> as_bytes(const std::vector<T>& v) {
  std::vector<std::uint8_t> b(v.size() * sizeof(T));
  std::memcpy(b.data(), v.data(), b.size());
  return b;
}

// JPEG via libjpeg, grey (components 1) or RGB (3), quality 0..100.
inline void write_jpeg(const std::filesystem::path& path, int w, int h, int components,
                       const std::vector<std::uint8_t>& pixels, int quality = 95) {
  jpeg_compress_struct c{};
  jpeg_error_mgr err{};
  c.err = jpeg_std_error(&err);
  jpeg_create_compress(&c);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  jpeg_stdio_dest(&c, f);
  c.image_width = static_cast<JDIMENSION>(w);
  c.image_height = static_cast<JDIMENSION>(h);
  c.input_components = components;
  c.in_color_space = components == 1 ? JCS_GRAYSCALE : JCS_RGB;
  jpeg_set_defaults(&c);
  jpeg_set_quality(&c, quality, TRUE);
  jpeg_start_compress(&c, TRUE);
  while (c.next_scanline < c.image_height) {
    JSAMPROW row = const_cast<std::uint8_t*>(pixels.data()) +
                   static_cast<std::size_t>(c.next_scanline) * w * components;
    jpeg_write_scanlines(&c, &row, 1);
  }
  jpeg_finish_compress(&c);
  jpeg_destroy_compress(&c);
  std::fclose(f);
}

// Removes the file first: truncating an existing file makes ext4 flush it to disk on close
// (auto_da_alloc), which costs milliseconds per file in the loops of the bad-input tests.
inline void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
  std::ofstream(path, std::ios::binary) << bytes;
}
inline void write_bytes(const std::filesystem::path& path, const std::vector<std::uint8_t>& b) {
  std::error_code ec;
  std::filesystem::remove(path, ec);
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

}  // namespace startrail::testing_util
