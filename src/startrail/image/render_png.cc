#include "startrail/image/render_png.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "startrail/core/error.h"

namespace startrail {

float image_percentile(const Image& image, double percentile) {
  if (image.data.empty()) throw Error("image_percentile: the image is empty");
  std::vector<float> v;
  v.reserve(image.data.size());
  for (float f : image.data) {
    if (std::isfinite(f)) v.push_back(f);
  }
  if (v.empty()) return 0.0f;
  const double p = std::clamp(percentile, 0.0, 100.0) / 100.0;
  const auto k = static_cast<std::size_t>(std::lround(p * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

RgbImage render_grey(const Image& image, const StretchOptions& options) {
  if (image.empty()) throw Error("render_grey: the image is empty");
  if (!(options.low_percentile < options.high_percentile)) {
    throw Error("render_grey: low_percentile must be below high_percentile");
  }
  const double lo = image_percentile(image, options.low_percentile);
  double hi = image_percentile(image, options.high_percentile);
  if (!(hi > lo)) {
    // Mostly-flat image: use the full range so isolated bright pixels still show.
    hi = *std::max_element(image.data.begin(), image.data.end());
  }
  RgbImage out(image.width, image.height);
  const double range = hi - lo;
  const double a = options.asinh_softness > 0 ? options.asinh_softness : 0.02;
  const double norm = std::asinh(1.0 / a);
  for (std::size_t i = 0; i < image.data.size(); ++i) {
    double t = range > 0 ? (static_cast<double>(image.data[i]) - lo) / range : 0.0;
    if (!std::isfinite(t)) t = 0.0;
    t = std::clamp(t, 0.0, 1.0);
    if (options.stretch == Stretch::kAsinh) t = std::asinh(t / a) / norm;
    const auto g = static_cast<std::uint8_t>(std::lround(std::clamp(t, 0.0, 1.0) * 255.0));
    out.rgb[3 * i] = out.rgb[3 * i + 1] = out.rgb[3 * i + 2] = g;
  }
  return out;
}

void draw_pixel(RgbImage& img, int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  std::uint8_t* p = img.at(x, y);
  p[0] = c.r;
  p[1] = c.g;
  p[2] = c.b;
}

namespace {
int round_px(double v) {
  if (!std::isfinite(v)) return -1000000000;
  v = std::clamp(v, -1e9, 1e9);
  return static_cast<int>(std::lround(v));
}
}  // namespace

void draw_line(RgbImage& img, double x0, double y0, double x1, double y1, Rgb c) {
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) {
    return;
  }
  const double len = std::max(std::abs(x1 - x0), std::abs(y1 - y0));
  // Clip absurdly long lines to a sane number of steps (they are mostly off-picture).
  const double limit = 4.0 * (img.width + img.height) + 4.0;
  const int steps = static_cast<int>(std::ceil(std::min(len, limit)));
  if (steps == 0) {
    draw_pixel(img, round_px(x0), round_px(y0), c);
    return;
  }
  for (int i = 0; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    draw_pixel(img, round_px(x0 + t * (x1 - x0)), round_px(y0 + t * (y1 - y0)), c);
  }
}

void draw_circle(RgbImage& img, double cx, double cy, double radius, Rgb c) {
  if (!std::isfinite(cx) || !std::isfinite(cy) || !std::isfinite(radius) || radius < 0) return;
  radius = std::min(radius, 4.0 * (img.width + img.height));
  const int n = std::max(8, static_cast<int>(std::ceil(2.0 * std::numbers::pi * radius * 1.5)));
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * std::numbers::pi * i / n;
    draw_pixel(img, round_px(cx + radius * std::cos(a)), round_px(cy + radius * std::sin(a)), c);
  }
}

void draw_cross(RgbImage& img, double cx, double cy, double size, Rgb c) {
  draw_line(img, cx - size, cy, cx + size, cy, c);
  draw_line(img, cx, cy - size, cx, cy + size, c);
}

void draw_x(RgbImage& img, double cx, double cy, double size, Rgb c) {
  draw_line(img, cx - size, cy - size, cx + size, cy + size, c);
  draw_line(img, cx - size, cy + size, cx + size, cy - size, c);
}

}  // namespace startrail
