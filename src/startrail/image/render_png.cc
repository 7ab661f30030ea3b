#include "startrail/image/render_png.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define STARTRAIL_LEVELS_AVX2 1
#endif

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

namespace {

int round_px(double v) {
  if (!std::isfinite(v)) return -1000000000;
  v = std::clamp(v, -1e9, 1e9);
  return static_cast<int>(std::lround(v));
}

// The geometry of the markers, once for both picture types: `plot(x, y)` is called for each
// pixel (it clips).
template <class Plot>
void line_pixels(int width, int height, double x0, double y0, double x1, double y1, Plot plot) {
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) {
    return;
  }
  const double len = std::max(std::abs(x1 - x0), std::abs(y1 - y0));
  // Clip absurdly long lines to a sane number of steps (they are mostly off-picture).
  const double limit = 4.0 * (width + height) + 4.0;
  const int steps = static_cast<int>(std::ceil(std::min(len, limit)));
  if (steps == 0) {
    plot(round_px(x0), round_px(y0));
    return;
  }
  for (int i = 0; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    plot(round_px(x0 + t * (x1 - x0)), round_px(y0 + t * (y1 - y0)));
  }
}

// Points at angles 2π i / n, n ≈ 1.5 per pixel of circumference. The angle advances by a
// rotation (four products a point) rather than a sine and cosine per point: a frame's
// overlay draws thousands of them, and the rotation's rounding drift over a few hundred
// steps (~1e-14) is far below a pixel.
template <class Plot>
void circle_pixels(int width, int height, double cx, double cy, double radius, Plot plot) {
  if (!std::isfinite(cx) || !std::isfinite(cy) || !std::isfinite(radius) || radius < 0) return;
  radius = std::min(radius, 4.0 * (width + height));
  const int n = std::max(8, static_cast<int>(std::ceil(2.0 * std::numbers::pi * radius * 1.5)));
  const double step = 2.0 * std::numbers::pi / n;
  const double cs = std::cos(step), sn = std::sin(step);
  double c = 1.0, s = 0.0;
  for (int i = 0; i < n; ++i) {
    plot(round_px(cx + radius * c), round_px(cy + radius * s));
    const double c_next = c * cs - s * sn;
    s = s * cs + c * sn;
    c = c_next;
  }
}

template <class Plot>
void cross_pixels(int w, int h, double cx, double cy, double size, Plot plot) {
  line_pixels(w, h, cx - size, cy, cx + size, cy, plot);
  line_pixels(w, h, cx, cy - size, cx, cy + size, plot);
}

template <class Plot>
void x_pixels(int w, int h, double cx, double cy, double size, Plot plot) {
  line_pixels(w, h, cx - size, cy - size, cx + size, cy + size, plot);
  line_pixels(w, h, cx - size, cy + size, cx + size, cy - size, plot);
}

}  // namespace

void draw_pixel(RgbImage& img, int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  std::uint8_t* p = img.at(x, y);
  p[0] = c.r;
  p[1] = c.g;
  p[2] = c.b;
}

void draw_line(RgbImage& img, double x0, double y0, double x1, double y1, Rgb c) {
  line_pixels(img.width, img.height, x0, y0, x1, y1,
              [&](int x, int y) { draw_pixel(img, x, y, c); });
}

void draw_circle(RgbImage& img, double cx, double cy, double radius, Rgb c) {
  circle_pixels(img.width, img.height, cx, cy, radius,
                [&](int x, int y) { draw_pixel(img, x, y, c); });
}

void draw_cross(RgbImage& img, double cx, double cy, double size, Rgb c) {
  cross_pixels(img.width, img.height, cx, cy, size,
               [&](int x, int y) { draw_pixel(img, x, y, c); });
}

void draw_x(RgbImage& img, double cx, double cy, double size, Rgb c) {
  x_pixels(img.width, img.height, cx, cy, size, [&](int x, int y) { draw_pixel(img, x, y, c); });
}

void draw_pixel(IndexedImage& img, int x, int y, std::uint8_t index) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  img.at(x, y) = index;
}

void draw_line(IndexedImage& img, double x0, double y0, double x1, double y1, std::uint8_t index) {
  line_pixels(img.width, img.height, x0, y0, x1, y1,
              [&](int x, int y) { draw_pixel(img, x, y, index); });
}

void draw_circle(IndexedImage& img, double cx, double cy, double radius, std::uint8_t index) {
  circle_pixels(img.width, img.height, cx, cy, radius,
                [&](int x, int y) { draw_pixel(img, x, y, index); });
}

void draw_cross(IndexedImage& img, double cx, double cy, double size, std::uint8_t index) {
  cross_pixels(img.width, img.height, cx, cy, size,
               [&](int x, int y) { draw_pixel(img, x, y, index); });
}

void draw_x(IndexedImage& img, double cx, double cy, double size, std::uint8_t index) {
  x_pixels(img.width, img.height, cx, cy, size,
           [&](int x, int y) { draw_pixel(img, x, y, index); });
}

namespace {

struct DisplayRange {
  double lo = 0, hi = 0;
};

// Pixels above `bound` (finite ones) collected, and the finite pixels counted, in one pass
// of blocks: a block is compared and counted with vector instructions, and only a block
// holding a pixel above the bound is walked again to collect it (a star field: a few
// thousand pixels of a million).
__attribute__((target_clones("avx2", "default"))) std::size_t collect_above(
    const float* data, std::size_t n, float bound, std::vector<float>& above) {
  std::size_t finite = 0;
  constexpr std::size_t kBlock = 64;
  for (std::size_t b = 0; b < n; b += kBlock) {
    const std::size_t e = std::min(n, b + kBlock);
    int hits = 0, ok = 0;
    for (std::size_t i = b; i < e; ++i) {
      const float v = data[i];
      const int fin = std::fabs(v) <= FLT_MAX;
      ok += fin;
      hits += fin & (v > bound);
    }
    finite += static_cast<std::size_t>(ok);
    if (hits == 0) continue;
    for (std::size_t i = b; i < e; ++i)
      if (data[i] > bound && std::fabs(data[i]) <= FLT_MAX) above.push_back(data[i]);
  }
  return finite;
}

DisplayRange display_range(const Image& image, const StretchOptions& options) {
  const std::size_t w = static_cast<std::size_t>(image.width);
  const std::size_t h = static_cast<std::size_t>(image.height);
  // Whole rows, evenly spaced: ≥ 8,192 samples put a star field's sky level within 2 % of
  // its noise σ of the full image's.
  constexpr std::size_t kMinSamples = 8192;
  const std::size_t rows_wanted = (kMinSamples + w - 1) / w;
  const std::size_t step = std::max<std::size_t>(1, h / std::max<std::size_t>(1, rows_wanted));
  std::vector<float> sample;
  sample.reserve(((h + step - 1) / step) * w);
  for (std::size_t y = 0; y < h; y += step) {
    const float* row = image.data.data() + y * w;
    for (std::size_t x = 0; x < w; ++x)
      if (std::fabs(row[x]) <= FLT_MAX) sample.push_back(row[x]);
  }
  DisplayRange r;
  if (sample.empty()) return r;
  auto rank_of = [](double p, std::size_t n) {
    const double q = std::clamp(p, 0.0, 100.0) / 100.0;
    return static_cast<std::size_t>(std::lround(q * static_cast<double>(n - 1)));
  };
  auto select = [&](std::size_t from, std::size_t k, std::size_t to) {
    const auto it = sample.begin();
    std::nth_element(it + static_cast<std::ptrdiff_t>(from), it + static_cast<std::ptrdiff_t>(k),
                     it + static_cast<std::ptrdiff_t>(to));
    return sample[k];
  };
  const std::size_t m = sample.size();
  const double tail = 100.0 - std::clamp(options.high_percentile, 0.0, 100.0);
  // The high end exactly when it is a small tail (the top 0.1 % or less: star cores), from
  // the pixels above a bound taken from the sample where ~8 times that tail lies above.
  const bool exact_high = step > 1 && tail <= 0.1;
  const std::size_t k_bound = rank_of(100.0 - 8.0 * tail, m);
  const std::size_t k_hi = rank_of(options.high_percentile, m);
  const std::size_t k_lo = rank_of(options.low_percentile, m);
  float bound = 0;
  if (exact_high && k_bound < k_hi && k_lo < k_bound) {  // three selections on shrinking ranges
    bound = select(0, k_bound, m);
    r.hi = select(k_bound, k_hi, m);
    r.lo = select(0, k_lo, k_bound);
  } else {
    r.hi = select(0, k_hi, m);
    r.lo = select(0, k_lo, k_hi + 1);
    bound = static_cast<float>(r.lo);
  }
  if (exact_high) {
    std::vector<float> above;
    const std::size_t n = collect_above(image.data.data(), image.data.size(), bound, above);
    const std::size_t rank = n > 0 ? rank_of(options.high_percentile, n) : 0;
    if (n > 0 && n - above.size() <= rank) {
      const std::size_t k = rank - (n - above.size());
      std::nth_element(above.begin(), above.begin() + static_cast<std::ptrdiff_t>(k), above.end());
      r.hi = above[k];
    }  // else (the sampled rows held the brightest pixels) the sample's value stays
  }
  if (!(r.hi > r.lo)) {
    // Mostly-flat image: up to the brightest pixel, so isolated bright pixels still show.
    float mx = -INFINITY;
    for (float v : image.data)
      if (std::fabs(v) <= FLT_MAX && v > mx) mx = v;
    r.hi = mx;
  }
  return r;
}

// Ramp level of every pixel from a table of `lut` (steps of (hi − lo) / steps), vectorised
// (gathers) where the CPU has AVX2.
__attribute__((target_clones("avx2", "default"))) void levels_from_table(
    const float* __restrict data, std::size_t n, float lo, float scale, float top,
    const std::int32_t* __restrict lut, std::uint8_t* __restrict out) {
  for (std::size_t i = 0; i < n; ++i) {
    float t = (data[i] - lo) * scale;
    t = t > 0.0f ? t : 0.0f;  // NaN: 0 (black)
    t = t < top ? t : top;
    out[i] = static_cast<std::uint8_t>(lut[static_cast<int>(t)]);
  }
}

// The stretch as 8 cubic pieces in t ∈ [0, 1] (piece k on [k/8, (k+1)/8), local u ∈ [0, 1)):
// level = c0 + u (c1 + u (c2 + u c3)), coefficients per piece in c[order][piece]. With
// AVX2 the piece's coefficients are picked by a register permute, not a memory gather:
// about twice as fast as the table on this machine.
struct CubicPieces {
  alignas(32) float c[4][8];
};

// Interpolates `level(t)` at 4 Chebyshev nodes per piece; false when the cubics miss it
// anywhere by more than 0.2 of a level (a very hard asinh knee), for the table instead.
template <class Level>
bool fit_cubic_pieces(Level level, CubicPieces& out) {
  for (int k = 0; k < 8; ++k) {
    double a[4][5];
    for (int j = 0; j < 4; ++j) {
      const double u = 0.5 - 0.5 * std::cos((2 * j + 1) * std::numbers::pi / 8);
      a[j][0] = 1;
      for (int e = 1; e < 4; ++e) a[j][e] = a[j][e - 1] * u;
      a[j][4] = level((k + u) / 8);
    }
    for (int col = 0; col < 4; ++col) {  // Gauss-Jordan with partial pivoting
      int piv = col;
      for (int r = col + 1; r < 4; ++r)
        if (std::abs(a[r][col]) > std::abs(a[piv][col])) piv = r;
      for (int e = 0; e < 5; ++e) std::swap(a[col][e], a[piv][e]);
      for (int r = 0; r < 4; ++r) {
        if (r == col) continue;
        const double f = a[r][col] / a[col][col];
        for (int e = col; e < 5; ++e) a[r][e] -= f * a[col][e];
      }
    }
    for (int e = 0; e < 4; ++e) out.c[e][k] = static_cast<float>(a[e][4] / a[e][e]);
    for (int i = 0; i <= 64; ++i) {
      const double u = i / 64.0;
      const double p = out.c[0][k] + u * (out.c[1][k] + u * (out.c[2][k] + u * out.c[3][k]));
      if (!(std::abs(p - level((k + u) / 8)) <= 0.2)) return false;
    }
  }
  return true;
}

#ifdef STARTRAIL_LEVELS_AVX2
__attribute__((target("avx2,fma"))) inline __m256i cubic_levels8(const float* p, __m256 lo,
                                                                 __m256 scale, __m256 top,
                                                                 const CubicPieces& c) {
  __m256 t = _mm256_mul_ps(_mm256_sub_ps(_mm256_loadu_ps(p), lo), scale);
  t = _mm256_min_ps(_mm256_max_ps(t, _mm256_setzero_ps()), top);  // max(NaN, 0) = 0: black
  const __m256i piece = _mm256_cvttps_epi32(t);
  const __m256 u = _mm256_sub_ps(t, _mm256_cvtepi32_ps(piece));
  __m256 r = _mm256_permutevar8x32_ps(_mm256_load_ps(c.c[3]), piece);
  r = _mm256_fmadd_ps(r, u, _mm256_permutevar8x32_ps(_mm256_load_ps(c.c[2]), piece));
  r = _mm256_fmadd_ps(r, u, _mm256_permutevar8x32_ps(_mm256_load_ps(c.c[1]), piece));
  r = _mm256_fmadd_ps(r, u, _mm256_permutevar8x32_ps(_mm256_load_ps(c.c[0]), piece));
  return _mm256_cvtps_epi32(r);  // to nearest
}

// Levels of n pixels (n a multiple of 32) from the cubic pieces; t = (v − lo) · scale ∈ [0, 8).
__attribute__((target("avx2,fma"))) void levels_from_cubics(const float* data, std::size_t n,
                                                            float lo, float scale,
                                                            const CubicPieces& c,
                                                            std::uint8_t* out) {
  const __m256 vlo = _mm256_set1_ps(lo), vscale = _mm256_set1_ps(scale);
  const __m256 top = _mm256_set1_ps(7.99999f);
  const __m256i order = _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7);
  for (std::size_t i = 0; i + 32 <= n; i += 32) {
    const __m256i a = cubic_levels8(data + i, vlo, vscale, top, c);
    const __m256i b = cubic_levels8(data + i + 8, vlo, vscale, top, c);
    const __m256i d = cubic_levels8(data + i + 16, vlo, vscale, top, c);
    const __m256i e = cubic_levels8(data + i + 24, vlo, vscale, top, c);
    // int32 → uint8 with saturation; the packs work per 128-bit lane, the permute restores
    // the order.
    const __m256i bytes = _mm256_permutevar8x32_epi32(
        _mm256_packus_epi16(_mm256_packs_epi32(a, b), _mm256_packs_epi32(d, e)), order);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i), bytes);
  }
}
#endif

}  // namespace

IndexedImage render_grey_indexed(const Image& image, const StretchOptions& options) {
  IndexedImage out;
  render_grey_indexed(image, out, options);
  return out;
}

void render_grey_indexed(const Image& image, IndexedImage& out, const StretchOptions& options) {
  if (image.empty()) throw Error("render_grey_indexed: the image is empty");
  if (!(options.low_percentile < options.high_percentile)) {
    throw Error("render_grey_indexed: low_percentile must be below high_percentile");
  }
  const DisplayRange dr = display_range(image, options);
  out.width = image.width;
  out.height = image.height;
  out.index.resize(image.data.size());  // not zeroed: every pixel is written below
  out.palette.resize(kGreyRampLevels);
  for (int k = 0; k < kGreyRampLevels; ++k) {
    const auto g = static_cast<std::uint8_t>(std::lround(255.0 * k / (kGreyRampLevels - 1)));
    out.palette[static_cast<std::size_t>(k)] = {g, g, g};
  }
  constexpr int kSteps = 8192;
  const double a = options.asinh_softness > 0 ? options.asinh_softness : 0.02;
  const double norm = std::asinh(1.0 / a);
  // Ramp level k starts where the stretch reaches (k − ½) / (levels − 1); each table step
  // holds the level at its middle.
  std::vector<double> starts;
  for (int k = 1; k < kGreyRampLevels; ++k) {
    const double u = (k - 0.5) / (kGreyRampLevels - 1);
    starts.push_back(options.stretch == Stretch::kAsinh ? a * std::sinh(u * norm) : u);
  }
  std::vector<std::int32_t> lut(kSteps);
  std::int32_t level = 0;
  for (int j = 0; j < kSteps; ++j) {
    const double t = (j + 0.5) / kSteps;
    while (level < kGreyRampLevels - 1 && starts[static_cast<std::size_t>(level)] <= t) ++level;
    lut[static_cast<std::size_t>(j)] = level;
  }
  const double range = dr.hi - dr.lo;
  const float lo = static_cast<float>(dr.lo);
  std::size_t done = 0;
#ifdef STARTRAIL_LEVELS_AVX2
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  CubicPieces cubic;
  auto stretch_level = [&](double t) {
    return (kGreyRampLevels - 1) *
           (options.stretch == Stretch::kAsinh ? std::asinh(t / a) / norm : t);
  };
  if (avx2 && fit_cubic_pieces(stretch_level, cubic)) {
    done = image.data.size() / 32 * 32;
    levels_from_cubics(image.data.data(), done, lo,
                       range > 0 ? static_cast<float>(8 / range) : 0.0f, cubic, out.index.data());
  }
#endif
  const float scale = range > 0 ? static_cast<float>(kSteps / range) : 0.0f;
  levels_from_table(image.data.data() + done, image.data.size() - done, lo, scale,
                    static_cast<float>(kSteps - 1), lut.data(), out.index.data() + done);
}

}  // namespace startrail
