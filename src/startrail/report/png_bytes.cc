// libpng reports errors by longjmp: encode() keeps every C++ object it uses alive in its
// caller (declared before setjmp), and the error callback only copies the message.
#include "startrail/report/png_bytes.h"

#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <vector>

#include "startrail/core/error.h"

namespace startrail::report {
namespace {

struct WriteState {
  std::string bytes;
  char message[256] = {0};
};

extern "C" void report_png_error(png_structp png, png_const_charp msg) {
  auto* st = static_cast<WriteState*>(png_get_error_ptr(png));
  std::snprintf(st->message, sizeof st->message, "%s", msg ? msg : "libpng error");
  png_longjmp(png, 1);
}
extern "C" void report_png_warning(png_structp, png_const_charp) {}
extern "C" void report_png_write(png_structp png, png_bytep data, png_size_t n) {
  auto* st = static_cast<WriteState*>(png_get_io_ptr(png));
  st->bytes.append(reinterpret_cast<const char*>(data), n);
}
extern "C" void report_png_flush(png_structp) {}

bool encode(WriteState* st, const std::vector<png_bytep>* rows, int width, int height, bool grey) {
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, st, report_png_error, report_png_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, info ? &info : nullptr);
    return false;
  }
  png_set_write_fn(png, st, report_png_write, report_png_flush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
               grey ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 9);
  png_write_info(png, info);
  png_write_image(png, const_cast<png_bytepp>(rows->data()));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

std::string encode_png(const RgbImage& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * image.height) {
    throw Error("encode_png: empty or inconsistent picture");
  }
  bool grey = true;
  for (std::size_t i = 0; i < image.rgb.size() && grey; i += 3) {
    grey = image.rgb[i] == image.rgb[i + 1] && image.rgb[i] == image.rgb[i + 2];
  }
  std::vector<std::uint8_t> pixels;
  if (grey) {
    pixels.resize(image.rgb.size() / 3);
    for (std::size_t i = 0; i < pixels.size(); ++i) pixels[i] = image.rgb[3 * i];
  } else {
    pixels = image.rgb;
  }
  const std::size_t stride = static_cast<std::size_t>(image.width) * (grey ? 1 : 3);
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.height));
  for (std::size_t y = 0; y < rows.size(); ++y) rows[y] = pixels.data() + y * stride;
  WriteState st;
  if (!encode(&st, &rows, image.width, image.height, grey)) {
    throw Error(std::string("encode_png: ") + st.message);
  }
  return st.bytes;
}

RgbImage shrink_average(const RgbImage& image, int factor) {
  if (factor <= 1) return image;
  const int w = (image.width + factor - 1) / factor, h = (image.height + factor - 1) / factor;
  RgbImage out(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      int sum[3] = {0, 0, 0}, n = 0;
      for (int dy = 0; dy < factor && y * factor + dy < image.height; ++dy) {
        for (int dx = 0; dx < factor && x * factor + dx < image.width; ++dx) {
          const std::uint8_t* p = image.at(x * factor + dx, y * factor + dy);
          for (int c = 0; c < 3; ++c) sum[c] += p[c];
          ++n;
        }
      }
      std::uint8_t* o = out.at(x, y);
      for (int c = 0; c < 3; ++c) o[c] = static_cast<std::uint8_t>((sum[c] + n / 2) / n);
    }
  }
  return out;
}

}  // namespace startrail::report
