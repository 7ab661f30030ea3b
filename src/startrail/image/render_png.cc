#include "startrail/image/render_png.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>

#include "startrail/core/error.h"

namespace startrail {

namespace {

// Nearest-rank percentiles of the finite pixels, exactly as a sort would give them, in a few
// linear passes instead of a copy and a selection of all pixels per percentile: a histogram
// of kBins bins over [min, max] (the bin index is a monotone function of the value, so a
// rank's value lies in the bin where the cumulative count passes it), then a selection among
// the values of that bin only.
std::vector<float> image_percentiles(const Image& image, const std::vector<double>& percentiles) {
  if (image.data.empty()) throw Error("image_percentile: the image is empty");
  std::vector<float> out(percentiles.size(), 0.0f);
  float mn = INFINITY, mx = -INFINITY;
  std::size_t n = 0;
  {
    float lo = INFINITY, hi = -INFINITY;  // locals: kept in registers
    std::size_t count = 0;
    for (float f : image.data) {
      const bool ok = std::fabs(f) <= FLT_MAX;
      lo = ok && f < lo ? f : lo;
      hi = ok && f > hi ? f : hi;
      count += ok;
    }
    mn = lo;
    mx = hi;
    n = count;
  }
  if (n == 0) return out;
  std::vector<std::size_t> ranks(percentiles.size());
  for (std::size_t i = 0; i < percentiles.size(); ++i) {
    const double p = std::clamp(percentiles[i], 0.0, 100.0) / 100.0;
    ranks[i] = static_cast<std::size_t>(std::lround(p * static_cast<double>(n - 1)));
  }
  if (!(mx > mn)) {
    std::fill(out.begin(), out.end(), mn);
    return out;
  }
  // 16384 bins, counted in four interleaved copies (a star frame's sky puts most pixels in
  // a few bins; one counter per bin would serialise on its increments).
  constexpr int kBins = 16384;
  const double scale_d = kBins / (static_cast<double>(mx) - mn);
  const float scale = std::isfinite(scale_d) ? static_cast<float>(scale_d) : 0.0f;
  auto bin_of = [mn, scale](float f) {
    const float b = (f - mn) * scale;  // monotone in f
    return b >= static_cast<float>(kBins - 1) ? kBins - 1 : static_cast<int>(b);
  };
  std::vector<std::uint32_t> copies(4 * kBins, 0);
  const std::size_t total = image.data.size();
  for (std::size_t i = 0; i < total; ++i) {
    const float f = image.data[i];
    if (std::isfinite(f)) ++copies[(i & 3u) * kBins + static_cast<std::size_t>(bin_of(f))];
  }
  std::vector<std::uint32_t> hist(kBins);
  for (std::size_t b = 0; b < static_cast<std::size_t>(kBins); ++b)
    hist[b] = copies[b] + copies[kBins + b] + copies[2 * kBins + b] + copies[3 * kBins + b];
  std::vector<float> in_bin;
  for (std::size_t i = 0; i < ranks.size(); ++i) {
    std::size_t below = 0;
    int b = 0;
    while (below + hist[static_cast<std::size_t>(b)] <= ranks[i]) below += hist[b++];
    in_bin.clear();
    for (float f : image.data)
      if (std::isfinite(f) && bin_of(f) == b) in_bin.push_back(f);
    const auto k = static_cast<std::ptrdiff_t>(ranks[i] - below);
    std::nth_element(in_bin.begin(), in_bin.begin() + k, in_bin.end());
    out[i] = in_bin[static_cast<std::size_t>(k)];
  }
  return out;
}

}  // namespace

float image_percentile(const Image& image, double percentile) {
  return image_percentiles(image, {percentile})[0];
}

RgbImage render_grey(const Image& image, const StretchOptions& options) {
  if (image.empty()) throw Error("render_grey: the image is empty");
  if (!(options.low_percentile < options.high_percentile)) {
    throw Error("render_grey: low_percentile must be below high_percentile");
  }
  const std::vector<float> p =
      image_percentiles(image, {options.low_percentile, options.high_percentile});
  const double lo = p[0];
  double hi = p[1];
  if (!(hi > lo)) {
    // Mostly-flat image: use the full range so isolated bright pixels still show.
    hi = *std::max_element(image.data.begin(), image.data.end());
  }
  RgbImage out(image.width, image.height);
  const double range = hi - lo;
  const double a = options.asinh_softness > 0 ? options.asinh_softness : 0.02;
  const double norm = std::asinh(1.0 / a);
  auto grey_of_t = [&](double t) {
    if (!std::isfinite(t)) t = 0.0;
    t = std::clamp(t, 0.0, 1.0);
    if (options.stretch == Stretch::kAsinh) t = std::asinh(t / a) / norm;
    return static_cast<std::uint8_t>(std::lround(std::clamp(t, 0.0, 1.0) * 255.0));
  };
  auto grey_exact = [&](float v) {
    return grey_of_t(range > 0 ? (static_cast<double>(v) - lo) / range : 0.0);
  };
  // The stretch is monotone in t, so grey level g starts at a threshold t_g (the inverse of
  // the stretch at g − ½). A table of kSteps intervals of t holds the level of every interval
  // with no threshold inside it (or within a margin); pixels in the intervals holding a
  // threshold are computed exactly, through a small cache of recent values (integer-valued
  // frames repeat a few sky values). Same output as the per-pixel stretch, much cheaper.
  constexpr int kSteps = 65536;
  std::vector<double> thresholds;  // t_g, g = 1..255
  for (int g = 1; g <= 255; ++g) {
    const double u = (g - 0.5) / 255.0;
    thresholds.push_back(options.stretch == Stretch::kAsinh ? a * std::sinh(u * norm) : u);
  }
  std::vector<std::int16_t> table(kSteps);
  {
    constexpr double kMargin = 1e-6;
    std::size_t below = 0;  // thresholds <= the interval's start
    for (int j = 0; j < kSteps; ++j) {
      const double t0 = static_cast<double>(j) / kSteps, t1 = static_cast<double>(j + 1) / kSteps;
      while (below < thresholds.size() && thresholds[below] <= t0 - kMargin) ++below;
      const bool pure = below == thresholds.size() || thresholds[below] > t1 + kMargin;
      const bool near_start = below < thresholds.size() && thresholds[below] <= t0 + kMargin;
      table[static_cast<std::size_t>(j)] =
          pure && !near_start ? static_cast<std::int16_t>(below) : std::int16_t{-1};
    }
  }
  struct CacheEntry {
    float value = NAN;
    std::uint8_t grey = 0;
  };
  std::vector<CacheEntry> cache(4096);
  auto grey_cached = [&](float v) {
    std::uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    CacheEntry& e = cache[(bits ^ (bits >> 12) ^ (bits >> 24)) & 4095u];
    if (!(e.value == v)) {
      e.value = v;
      e.grey = grey_exact(v);
    }
    return e.grey;
  };
  const std::uint8_t g_low = grey_of_t(0.0), g_high = grey_of_t(1.0);
  const double to_step = range > 0 ? kSteps / range : 0.0;
  for (std::size_t i = 0; i < image.data.size(); ++i) {
    const float v = image.data[i];
    std::uint8_t g;
    if (!(range > 0) || !std::isfinite(v)) {
      g = grey_exact(v);
    } else if (v <= lo) {
      g = g_low;
    } else if (v >= hi) {
      g = g_high;
    } else {
      const int j = std::min(kSteps - 1, static_cast<int>((v - lo) * to_step));
      const int t = table[static_cast<std::size_t>(j)];
      g = t >= 0 ? static_cast<std::uint8_t>(t) : grey_cached(v);
    }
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
