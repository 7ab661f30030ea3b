#pragma once
// 8-bit RGB pictures for looking at results: a display stretch of an Image, markers
// (circles, crosses, lines) drawn on top, written as PNG. Coordinates follow startrail's
// pixel convention (x right, y down, (0, 0) the centre of the top-left pixel); drawing
// outside the picture is clipped silently.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "startrail/image/image.h"

namespace startrail {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, 3 bytes (R, G, B) per pixel

  RgbImage() = default;
  RgbImage(int w, int h, std::uint8_t grey = 0)
      : width(w),
        height(h),
        rgb(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), grey) {}
  std::uint8_t* at(int x, int y) {
    return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x);
  }
  const std::uint8_t* at(int x, int y) const {
    return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x);
  }
};

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};
inline constexpr Rgb kRed{255, 0, 0};
inline constexpr Rgb kGreen{0, 255, 0};
inline constexpr Rgb kBlue{0, 96, 255};
inline constexpr Rgb kYellow{255, 255, 0};
inline constexpr Rgb kCyan{0, 255, 255};
inline constexpr Rgb kMagenta{255, 0, 255};
inline constexpr Rgb kWhite{255, 255, 255};

enum class Stretch { kLinear, kAsinh };

struct StretchOptions {
  Stretch stretch = Stretch::kAsinh;
  // Values at or below the low percentile map to black, at or above the high one to white
  // (percentiles of all pixels, 0..100). A star field is sky with a few stars: the median
  // (the sky level) is black, so the noise stays dark grey and cannot wash out the picture,
  // and only star cores (the top 0.005 % of a 1024² frame ≈ 50 px) reach white.
  double low_percentile = 50.0;
  double high_percentile = 99.995;
  // asinh softness: output = asinh(t / a) / asinh(1 / a) for t in [0, 1]; smaller a
  // brightens faint detail more. Ignored for kLinear. 0.25 lifts faint stars a few times
  // above a linear stretch without lifting the noise (at SNR 5 dB, +1σ of noise maps to
  // about 25 % grey).
  double asinh_softness = 0.25;
};

// Grey picture of `image` (R = G = B) using the stretch. A flat image maps to black.
RgbImage render_grey(const Image& image, const StretchOptions& options = {});

// The value at percentile p (0..100) of the image's pixels (nearest rank).
float image_percentile(const Image& image, double percentile);

void draw_pixel(RgbImage& img, int x, int y, Rgb colour);
// Circle outline of `radius` pixels about (cx, cy).
void draw_circle(RgbImage& img, double cx, double cy, double radius, Rgb colour);
// "+" marker with arms of half-length `size` pixels.
void draw_cross(RgbImage& img, double cx, double cy, double size, Rgb colour);
// "x" marker with arms of half-length `size` pixels.
void draw_x(RgbImage& img, double cx, double cy, double size, Rgb colour);
// Straight line from (x0, y0) to (x1, y1).
void draw_line(RgbImage& img, double x0, double y0, double x1, double y1, Rgb colour);

// 8-bit RGB PNG, atomic. Throws Error for an empty or inconsistent image.
void write_png_rgb(const std::filesystem::path& path, const RgbImage& image);

}  // namespace startrail
