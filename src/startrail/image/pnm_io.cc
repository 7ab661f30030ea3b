// PGM/PPM reading (Netpbm): P2/P5 grey, P3/P6 colour, maxval 1..65535, 16-bit samples
// big-endian. Values are kept as stored (not rescaled by maxval).
#include <fmt/format.h>

#include <cctype>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {

class PnmParser {
 public:
  PnmParser(const fs::path& path, const std::vector<std::uint8_t>& b) : path_(path), b_(b) {}

  // Skips whitespace and '#' comments.
  void skip_space() {
    while (pos_ < b_.size()) {
      if (b_[pos_] == '#') {
        while (pos_ < b_.size() && b_[pos_] != '\n' && b_[pos_] != '\r') ++pos_;
      } else if (std::isspace(b_[pos_])) {
        ++pos_;
      } else {
        break;
      }
    }
  }

  unsigned long number(const char* what, unsigned long max) {
    skip_space();
    if (pos_ >= b_.size()) {
      throw Error(
          fmt::format("cannot read PNM '{}': truncated, expected {}", path_.string(), what));
    }
    if (!std::isdigit(b_[pos_])) {
      throw Error(
          fmt::format("cannot read PNM '{}': byte {}: expected {} (a decimal number), got "
                      "'{}'",
                      path_.string(), pos_, what, static_cast<char>(b_[pos_])));
    }
    unsigned long v = 0;
    while (pos_ < b_.size() && std::isdigit(b_[pos_])) {
      v = v * 10 + static_cast<unsigned long>(b_[pos_] - '0');
      if (v > max) {
        throw Error(fmt::format("cannot read PNM '{}': {} exceeds {}", path_.string(), what, max));
      }
      ++pos_;
    }
    return v;
  }

  std::size_t pos_ = 0;
  const fs::path& path_;
  const std::vector<std::uint8_t>& b_;
};

}  // namespace

namespace detail {

Image read_pnm(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  if (bytes.size() < 2 || bytes[0] != 'P') {
    throw Error(fmt::format("cannot read PNM '{}': not a PNM file", path.string()));
  }
  const char kind = static_cast<char>(bytes[1]);
  if (kind != '2' && kind != '3' && kind != '5' && kind != '6') {
    throw Error(
        fmt::format("cannot read PNM '{}': unsupported variant P{} (expected P2/P5 grey "
                    "or P3/P6 colour)",
                    path.string(), kind));
  }
  const bool ascii = kind == '2' || kind == '3';
  const int channels = (kind == '3' || kind == '6') ? 3 : 1;
  PnmParser p(path, bytes);
  p.pos_ = 2;
  const unsigned long w = p.number("width", 1ul << 31);
  const unsigned long h = p.number("height", 1ul << 31);
  check_image_size(path, static_cast<long long>(w), static_cast<long long>(h));
  const unsigned long maxval = p.number("maxval", 65535);
  if (maxval == 0) throw Error(fmt::format("cannot read PNM '{}': maxval is 0", path.string()));
  const std::size_t n = static_cast<std::size_t>(w) * h * static_cast<std::size_t>(channels);
  PixelBuffer samples;  // resize() leaves them unset: each is written below
  if (ascii) {
    // Each sample takes at least one digit and one separator: refuse short files before
    // allocating.
    if (bytes.size() - p.pos_ + 1 < 2 * n) {
      throw Error(
          fmt::format("cannot read PNM '{}': truncated: {} samples cannot fit in the {} "
                      "bytes left",
                      path.string(), n, bytes.size() - p.pos_));
    }
    samples.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      samples[i] = static_cast<float>(p.number("a sample value", maxval));
    }
  } else {
    if (p.pos_ >= bytes.size() || !std::isspace(bytes[p.pos_])) {
      throw Error(fmt::format("cannot read PNM '{}': expected one whitespace byte after maxval",
                              path.string()));
    }
    ++p.pos_;
    const std::size_t bps = maxval < 256 ? 1 : 2;
    const std::size_t need = n * bps;
    const std::size_t have = bytes.size() - p.pos_;
    if (have < need) {
      throw Error(
          fmt::format("cannot read PNM '{}': truncated: expected {} bytes of pixel data, "
                      "found {}",
                      path.string(), need, have));
    }
    samples.resize(n);
    const std::uint8_t* d = bytes.data() + p.pos_;
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned v = bps == 1 ? d[i] : (static_cast<unsigned>(d[2 * i]) << 8) | d[2 * i + 1];
      if (v > maxval) {
        throw Error(fmt::format("cannot read PNM '{}': sample {} is {} > maxval {}", path.string(),
                                i, v, maxval));
      }
      samples[i] = static_cast<float>(v);
    }
  }
  Image image;  // not Image(w, h): a grey image takes the samples' buffer, no zero-filled other
  image.width = static_cast<int>(w);
  image.height = static_cast<int>(h);
  if (channels == 1) {
    image.data = std::move(samples);
  } else {
    image.data.resize(static_cast<std::size_t>(w) * h);
    for (std::size_t i = 0; i < image.data.size(); ++i) {
      image.data[i] = luma601(samples[3 * i], samples[3 * i + 1], samples[3 * i + 2]);
    }
  }
  int bits = 0;
  while ((1ul << bits) - 1 < maxval) ++bits;
  image.info.bit_depth = bits;
  image.info.saturation = static_cast<double>(maxval);
  return image;
}

}  // namespace detail
}  // namespace startrail
