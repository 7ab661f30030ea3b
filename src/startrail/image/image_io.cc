#include "startrail/image/image_io.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "startrail/core/error.h"
#include "startrail/image/image_io_detail.h"

namespace startrail {
namespace fs = std::filesystem;

namespace detail {

void check_image_size(const fs::path& path, long long width, long long height) {
  if (width < 1 || height < 1) {
    throw Error(
        fmt::format("'{}': image has zero size ({} x {} pixels)", path.string(), width, height));
  }
  if (width > kMaxImageSide || height > kMaxImageSide ||
      static_cast<unsigned long long>(width) * static_cast<unsigned long long>(height) >
          kMaxImagePixels) {
    throw Error(fmt::format(
        "'{}': image of {} x {} pixels is too large (at most {} per side and {} pixels)",
        path.string(), width, height, kMaxImageSide, kMaxImagePixels));
  }
}

std::vector<std::uint8_t> read_file_bytes(const fs::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    throw Error(fmt::format("cannot open image '{}': {}", path.string(), std::strerror(errno)));
  }
  std::vector<std::uint8_t> bytes;
  // One read of the whole file when its size is known (no growing buffer), then any rest.
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (!ec && size > 0 && size < (std::uintmax_t{1} << 34)) {
    bytes.resize(static_cast<std::size_t>(size));
    bytes.resize(std::fread(bytes.data(), 1, bytes.size(), f));
  }
  std::uint8_t buf[1 << 16];
  for (;;) {
    std::size_t n = std::fread(buf, 1, sizeof buf, f);
    bytes.insert(bytes.end(), buf, buf + n);
    if (n < sizeof buf) break;
  }
  bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw Error(fmt::format("read error on image '{}'", path.string()));
  return bytes;
}

std::size_t read_file_bytes(const fs::path& path, std::vector<std::uint8_t>& buf) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    throw Error(fmt::format("cannot open image '{}': {}", path.string(), std::strerror(errno)));
  }
  std::size_t n = 0;
  for (;;) {
    if (buf.size() - n < (std::size_t{1} << 16)) {  // grow: to the file's size, or double
      std::error_code ec;
      const auto size = fs::file_size(path, ec);
      const std::size_t want = !ec && size < (std::uintmax_t{1} << 34)
                                   ? static_cast<std::size_t>(size) + (std::size_t{1} << 16)
                                   : 0;
      buf.resize(std::max({want, 2 * buf.size(), n + (std::size_t{1} << 16)}));
    }
    const std::size_t got = std::fread(buf.data() + n, 1, buf.size() - n, f);
    n += got;
    if (got == 0) break;
  }
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw Error(fmt::format("read error on image '{}'", path.string()));
  return n;
}

void check_finite(const fs::path& path, const Image& image) {
  std::size_t bad = 0;
  std::size_t first = 0;
  for (std::size_t i = 0; i < image.data.size(); ++i) {
    if (!std::isfinite(image.data[i])) {
      if (bad == 0) first = i;
      ++bad;
    }
  }
  if (bad > 0) {
    const auto w = static_cast<std::size_t>(image.width);
    throw Error(fmt::format(
        "'{}': {} pixel(s) are NaN or infinite (first at x={}, y={}); startrail needs finite "
        "pixel values",
        path.string(), bad, first % w, first / w));
  }
}

}  // namespace detail

const char* image_format_name(ImageFormat format) {
  switch (format) {
    case ImageFormat::kFits:
      return "FITS";
    case ImageFormat::kPng:
      return "PNG";
    case ImageFormat::kTiff:
      return "TIFF";
    case ImageFormat::kJpeg:
      return "JPEG";
    case ImageFormat::kPnm:
      return "PNM";
    case ImageFormat::kUnknown:
      break;
  }
  return "unknown";
}

namespace {
ImageFormat detect_from_bytes(const std::uint8_t* b, std::size_t n) {
  auto starts = [&](const char* magic, std::size_t len) {
    return n >= len && std::memcmp(b, magic, len) == 0;
  };
  if (starts("SIMPLE  =", 9)) return ImageFormat::kFits;
  if (starts("\x89PNG\r\n\x1a\n", 8)) return ImageFormat::kPng;
  if (starts("II*\0", 4) || starts("MM\0*", 4) || starts("II+\0", 4) || starts("MM\0+", 4)) {
    return ImageFormat::kTiff;
  }
  if (starts("\xff\xd8\xff", 3)) return ImageFormat::kJpeg;
  if (n >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '7' &&
      (b[2] == ' ' || b[2] == '\t' || b[2] == '\n' || b[2] == '\r' || b[2] == '#')) {
    return ImageFormat::kPnm;
  }
  return ImageFormat::kUnknown;
}
}  // namespace

ImageFormat detect_image_format(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    throw Error(fmt::format("cannot read image '{}': it is a folder", path.string()));
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    throw Error(fmt::format("cannot open image '{}': {}", path.string(), std::strerror(errno)));
  }
  std::uint8_t head[16];
  std::size_t n = std::fread(head, 1, sizeof head, f);
  std::fclose(f);
  return detect_from_bytes(head, n);
}

Image read_image(const fs::path& path) {
  const ImageFormat format = detect_image_format(path);
  switch (format) {
    case ImageFormat::kFits:
      return detail::read_fits(path);
    case ImageFormat::kTiff:
      return detail::read_tiff(path);
    case ImageFormat::kPng:
      return detail::read_png(path, detail::read_file_bytes(path));
    case ImageFormat::kJpeg:
      return detail::read_jpeg(path, detail::read_file_bytes(path));
    case ImageFormat::kPnm:
      return detail::read_pnm(path, detail::read_file_bytes(path));
    case ImageFormat::kUnknown:
      break;
  }
  std::error_code ec;
  if (fs::file_size(path, ec) == 0 && !ec) {
    throw Error(fmt::format("cannot read image '{}': the file is empty", path.string()));
  }
  throw Error(fmt::format(
      "cannot read image '{}': unrecognised format (expected FITS, PNG, TIFF, JPEG or PGM/PPM)",
      path.string()));
}

}  // namespace startrail
