#pragma once
// The one image type of startrail: a single-channel float image, row-major
// (pixel (x, y) at data[y * width + x]), values in ADU as stored in the file (after FITS
// BZERO/BSCALE). Pixel convention (DESIGN.md): x right, y down, centre of the top-left pixel
// at (0, 0); FITS's 1-based, bottom-up convention is converted at the file edge.
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "startrail/core/uninitialized.h"

namespace startrail {

// What a frame's file says about when and how it was taken.
struct FrameInfo {
  std::optional<double> time_s;                // seconds from the data set's start (mid-exposure)
  std::optional<std::string> date_obs;         // ISO 8601 UTC of mid-exposure, if the file has one
  std::optional<double> exposure_s;            // exposure (integration) time, seconds
  std::optional<Eigen::Quaterniond> attitude;  // truth inertial→sensor, Hamilton scalar-first
  int bit_depth = 16;                          // significant bits of the sensor data
  double saturation = 65535;                   // value at or above which a pixel is saturated (ADU)
  std::map<std::string, std::string> keywords;  // other header cards (strings unquoted)
};

// Pixel storage: a std::vector<float> whose resize(n) leaves new pixels unset rather than
// zeroing them (DefaultInitAllocator), so that a reader that writes every pixel does not
// first clear 4 MB per 1024² frame. Everything else is std::vector's: vector(n, value),
// assign(n, value) and insert fill, and Image(w, h) is zeroed.
using PixelBuffer = std::vector<float, DefaultInitAllocator<float>>;

struct Image {
  int width = 0;
  int height = 0;
  PixelBuffer data;  // resize() does not zero: use assign(n, 0.0f) for a cleared buffer
  FrameInfo info;

  Image() = default;
  Image(int w, int h, float fill = 0.0f)
      : width(w),
        height(h),
        data(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill) {}
  // Pixels left unset: for a reader or renderer that writes every one of them.
  Image(int w, int h, Uninitialized) : width(w), height(h) {
    data.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  }
  float& at(int x, int y) { return data[static_cast<std::size_t>(y) * width + x]; }
  float at(int x, int y) const { return data[static_cast<std::size_t>(y) * width + x]; }
  bool empty() const { return data.empty(); }
};

// Pixels compared with a plain vector (found by argument-dependent lookup: PixelBuffer's
// allocator lives in this namespace).
inline bool operator==(const PixelBuffer& a, const std::vector<float>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end());
}

}  // namespace startrail
