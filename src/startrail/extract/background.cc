#include "startrail/extract/background.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "startrail/core/error.h"

namespace startrail {

namespace {

// Median of 9 finite values: Devillard's 19 compare-exchanges (branch-free min/max), the
// same value as the 5th smallest (std::nth_element).
float median_of_9(float* p) {
  auto op = [p](int a, int b) {
    const float lo = std::min(p[a], p[b]), hi = std::max(p[a], p[b]);
    p[a] = lo;
    p[b] = hi;
  };
  op(1, 2), op(4, 5), op(7, 8), op(0, 1), op(3, 4), op(6, 7), op(1, 2), op(4, 5), op(7, 8);
  op(0, 3), op(5, 8), op(4, 7), op(3, 6), op(1, 4), op(2, 5), op(4, 7), op(4, 2), op(6, 4);
  op(4, 2);
  return p[4];
}

}  // namespace

namespace {

// Order-preserving unsigned key of a finite float (negative values below positive ones).
inline std::uint32_t float_key(float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}

// Sorts v[0..n) ascending by counting when they are integers (below 2^23 in magnitude)
// spanning fewer than kMaxCountingRange values, as a tile of sky background does (~10σ of
// noise): one pass counts each value, one writes them out in order — about half the work of
// the radix passes below, whose bucket scatter waits on its own counters. The values written
// are the same floats. Returns false, nothing changed, for other samples.
bool counting_sort_integers(float* v, std::size_t n) {
  constexpr int kMaxCountingRange = 1024;
  int fractional = 0;
  for (std::size_t i = 0; i < n; ++i) {  // vectorised (no branch, integer sums)
    const float a = std::fabs(v[i]);
    fractional += ((a + 8388608.0f) - 8388608.0f != a) | !(a < 8388608.0f);
  }
  if (fractional != 0) return false;
  // Integer min/max: vectorised, unlike float min/max without -ffinite-math-only.
  int lo = static_cast<int>(v[0]), hi = lo;
  for (std::size_t i = 0; i < n; ++i) {
    const int x = static_cast<int>(v[i]);
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  if (hi - lo >= kMaxCountingRange) return false;
  const int base = lo;
  const std::size_t range = static_cast<std::size_t>(hi - base) + 1;
  thread_local std::vector<std::uint32_t> count;
  thread_local std::vector<float> out;
  count.assign(range, 0);
  out.resize(n + 8);
  for (std::size_t i = 0; i < n; ++i)
    ++count[static_cast<std::size_t>(static_cast<int>(v[i]) - base)];
  // Each value is written 8 times, unconditionally, then the cursor moves by its count: no
  // branch per value unless one occurs more than 8 times.
  float* o = out.data();
  std::size_t k = 0;
  for (std::size_t b = 0; b < range; ++b) {
    const float value = static_cast<float>(base + static_cast<int>(b));
    const std::uint32_t c = count[b];
    for (int j = 0; j < 8; ++j) o[k + j] = value;
    if (c > 8) [[unlikely]]
      for (std::uint32_t j = 8; j < c; ++j) o[k + j] = value;
    k += c;
  }
  std::memcpy(v, o, n * sizeof(float));
  return true;
}

// Sorts v[0..n) ascending (finite values): an LSD radix sort of the float keys over only the
// bits that differ between them (integer-valued data leave the low mantissa bits constant,
// and a tile's values share the top ones: typically 10–13 varying bits, two passes of 5–7
// bits, 32–128 buckets). Branch-free, unlike a comparison sort of a tile's 169 samples,
// which is dominated by mispredicted branches. The histogram of a pass is counted into two
// interleaved tables: background samples share few digit values, and one table's
// increments would wait on each other through memory. Tiny arrays use std::sort.
void sort_floats(float* v, std::size_t n) {
  if (n < 32) {
    std::sort(v, v + n);
    return;
  }
  if (counting_sort_integers(v, n)) return;
  thread_local std::vector<std::uint32_t> keys, tmp;
  keys.resize(n);
  tmp.resize(n);
  std::uint32_t* src = keys.data();
  std::uint32_t* dst = tmp.data();
  std::uint32_t all_or = 0, all_and = ~0u;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t k = float_key(v[i]);
    src[i] = k;
    all_or |= k;
    all_and &= k;
  }
  const std::uint32_t varying = all_or & ~all_and;
  if (varying == 0) return;  // all equal
  const int lo = __builtin_ctz(varying);
  const int bits = 32 - __builtin_clz(varying) - lo;
  constexpr int kMaxDigit = 8;
  const int passes = (bits + kMaxDigit - 1) / kMaxDigit;
  const int digit = (bits + passes - 1) / passes;
  const std::uint32_t mask = (1u << digit) - 1u;
  const std::size_t buckets = std::size_t{1} << digit;
  for (int p = 0; p < passes; ++p) {
    const int shift = lo + p * digit;
    std::uint32_t count[2][(1 << kMaxDigit) + 1];
    std::memset(count, 0, sizeof count);
    std::size_t i = 0;
    for (; i + 2 <= n; i += 2) {
      ++count[0][(src[i] >> shift) & mask];
      ++count[1][(src[i + 1] >> shift) & mask];
    }
    if (i < n) ++count[0][(src[i] >> shift) & mask];
    std::uint32_t sum = 0;  // exclusive prefix sums: each bucket's first slot
    for (std::size_t d = 0; d < buckets; ++d) {
      const std::uint32_t c = count[0][d] + count[1][d];
      count[0][d] = sum;
      sum += c;
    }
    for (std::size_t j = 0; j < n; ++j) dst[count[0][(src[j] >> shift) & mask]++] = src[j];
    std::swap(src, dst);
  }
  for (std::size_t i = 0; i < n; ++i) {  // back from keys to floats
    const std::uint32_t k = src[i];
    const std::uint32_t u = (k & 0x80000000u) ? (k & 0x7fffffffu) : ~k;
    std::memcpy(v + i, &u, sizeof u);
  }
}

// Median of the sorted s[0..n), n >= 1, as median_of computes it (float, the mean of the two
// middle values for even n).
inline float sorted_median(const float* s, std::size_t n) {
  const std::size_t mid = n / 2;
  return n % 2 == 0 ? 0.5f * (s[mid] + s[mid - 1]) : s[mid];
}

// Median of |s[i] - med| over the sorted s[0..n): the deviations right of med,
// A[i] = |s[right + i] − med|, and left of it, B[j] = |s[right − 1 − j] − med|, are two
// sorted sequences (rounding is monotone), and the k-th smallest of their union is found by
// a binary search for how many of the first k + 1 come from A: O(log n) instead of a
// k-step merge with unpredictable branches. The values are those of the merge.
float sorted_mad(const float* s, std::size_t n, float med) {
  const std::size_t right = static_cast<std::size_t>(std::lower_bound(s, s + n, med) - s);
  const std::size_t na = n - right, nb = right;
  auto a_dev = [&](std::size_t i) { return std::fabs(s[right + i] - med); };
  auto b_dev = [&](std::size_t j) { return std::fabs(s[right - 1 - j] - med); };
  auto kth = [&](std::size_t k) {  // k-th smallest (0-based) deviation, k < n
    const std::size_t m = k + 1;
    std::size_t lo = m > nb ? m - nb : 0, hi = std::min(m, na);
    // Smallest i in [lo, hi] with i == na, or m − i == 0, or B[m − i − 1] <= A[i].
    while (lo < hi) {
      const std::size_t i = lo + (hi - lo) / 2;
      if (m - i == 0 || b_dev(m - i - 1) <= a_dev(i))
        hi = i;
      else
        lo = i + 1;
    }
    const std::size_t i = lo, j = m - lo;
    if (i == 0) return b_dev(j - 1);
    if (j == 0) return a_dev(i - 1);
    return std::max(a_dev(i - 1), b_dev(j - 1));
  };
  const std::size_t mid = n / 2;
  const float cur = kth(mid);
  return n % 2 == 0 ? 0.5f * (cur + kth(mid - 1)) : cur;
}

// Variance of a unit Gaussian truncated to ±t, relative to the untruncated one.
double truncated_variance_ratio(double t) {
  if (!std::isfinite(t) || t > 12) return 1;
  const double phi = std::exp(-0.5 * t * t) / std::sqrt(2 * M_PI);
  const double mass = std::erf(t / std::sqrt(2.0));
  return mass > 0 ? std::max(1e-3, 1 - 2 * t * phi / mass) : 1e-3;
}

// Standard deviation of s[0..n) about their mean, corrected for a clip at ±half_width about
// the centre (fixed point of σ = s / √ratio(half_width / σ); a few passes converge).
// One pass over the samples, about a shift c (the middle sample: the sums stay small), into
// four independent accumulators: a single running double sum waits 4 cycles per sample on
// the previous addition, and this sum is most of robust_stats' time per tile. For integer
// samples (c is one of them) every term and partial sum is exact, so the order of
// summation changes nothing; s² = (Σd² − (Σd)²/n) / (n − 1) with d = x − c.
double clipped_standard_deviation(const float* s, std::size_t n, double half_width,
                                  double* mean_out) {
  if (n < 3) return 0;
  const double c = s[n / 2];
  double sum[4] = {0, 0, 0, 0}, sum2[4] = {0, 0, 0, 0};
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4)
    for (std::size_t k = 0; k < 4; ++k) {
      const double d = s[i + k] - c;
      sum[k] += d;
      sum2[k] += d * d;
    }
  for (; i < n; ++i) {
    const double d = s[i] - c;
    sum[0] += d;
    sum2[0] += d * d;
  }
  const double total = (sum[0] + sum[1]) + (sum[2] + sum[3]);
  const double total2 = (sum2[0] + sum2[1]) + (sum2[2] + sum2[3]);
  const double nd = static_cast<double>(n);
  *mean_out = c + total / nd;
  const double sd = std::sqrt(std::max(0.0, total2 - total * total / nd) / (nd - 1));
  double sigma = sd;
  for (int it = 0; it < 8 && sigma > 0; ++it) {
    const double next = sd / std::sqrt(truncated_variance_ratio(half_width / sigma));
    const bool converged = std::abs(next - sigma) <= 1e-7 * sigma;
    sigma = next;
    if (converged) break;  // each pass shrinks the step ~20×: 4–5 passes, not 8
  }
  return sigma;
}

}  // namespace

// Sorted once; each clipping pass then narrows a range of the sorted samples (the values
// inside [lo, hi] are contiguous), so the median is read off and the MAD merged from the two
// sides of the median: the same statistics as median_of on the clipped set, without the
// repeated selections.
RobustStats robust_stats(std::vector<float>& values, double clip_sigma, int iterations) {
  RobustStats s;
  std::size_t n = values.size();
  if (n == 0) return s;
  float* v = values.data();
  sort_floats(v, n);
  std::size_t a = 0, b = n;  // the clipped set: v[a..b)
  double med = 0, sigma = 0, prev_med = 0;
  double clip_half_width = INFINITY;  // half-width of the bounds v[a..b) was clipped to
  for (int it = 0; it <= iterations; ++it) {
    const std::size_t m = b - a;
    med = sorted_median(v + a, m);
    sigma = 1.4826 * sorted_mad(v + a, m, static_cast<float>(med));
    if (sigma <= 0) {  // quantised or constant data: fall back to the standard deviation
      double sum2 = 0;
      for (std::size_t i = a; i < b; ++i) sum2 += (v[i] - med) * (v[i] - med);
      sigma = std::sqrt(sum2 / static_cast<double>(m));
    }
    if (it == iterations || sigma <= 0) break;
    // Converged: the last clipping pass moved the median by less than 1 % of σ.
    if (it > 0 && std::abs(med - prev_med) < 0.01 * sigma) break;
    prev_med = med;
    const float lo = static_cast<float>(med - clip_sigma * sigma);
    const float hi = static_cast<float>(med + clip_sigma * sigma);
    const std::size_t a1 = static_cast<std::size_t>(std::lower_bound(v + a, v + b, lo) - v);
    const std::size_t b1 = static_cast<std::size_t>(std::upper_bound(v + a1, v + b, hi) - v);
    const std::size_t kept = b1 - a1;
    if (kept == m || kept < 3) break;
    a = a1;
    b = b1;
    clip_half_width = clip_sigma * sigma;
  }
  s.clipped_mean = med;
  s.clipped_std = clipped_standard_deviation(v + a, b - a, clip_half_width, &s.clipped_mean);
  if (a > 0) std::copy(v + a, v + b, v);  // the clipped samples first, sorted
  s.median = med;
  s.sigma = sigma;
  s.used = b - a;
  return s;
}

namespace {

// The level of a set of samples: their clipped median, except for integers whose σ is below
// 1 ADU. The median of integers is an integer, off the mean pixel value by up to ½ ADU —
// more than ½σ there, and the matched filter passes a level error whole while it divides
// the noise by ~3.7 (σ = 1 px): at σ = 0.55 ADU such an error is ~2σ_f, a threshold of 5σ_f
// becomes 3σ_f and the frame fills with false detections. The clipped mean is the
// expected pixel value, rounding included. Above 1 ADU the median is kept (its error ≤ ½σ,
// and level_error states it).
double quantized_level(const RobustStats& s, bool integers) {
  return integers && s.sigma < 1.0 && s.used >= 3 ? s.clipped_mean : s.median;
}

}  // namespace

BackgroundMap estimate_background(const Image& image, const BackgroundOptions& o) {
  if (o.tile_size < 4)
    throw Error(fmt::format("background: tile_size must be >= 4, got {}", o.tile_size));
  if (o.sample_step < 1)
    throw Error(fmt::format("background: sample_step must be >= 1, got {}", o.sample_step));
  if (!(o.clip_sigma > 0))
    throw Error(fmt::format("background: clip_sigma must be > 0, got {}", o.clip_sigma));
  if (!(o.quantized_noise_floor >= 0) || !std::isfinite(o.quantized_noise_floor))
    throw Error(fmt::format("background: quantized_noise_floor must be >= 0 ADU, got {}",
                            o.quantized_noise_floor));
  BackgroundMap m;
  m.width = image.width;
  m.height = image.height;
  if (image.empty() || image.width <= 0 || image.height <= 0) return m;
  m.tile_size = std::min({o.tile_size, image.width, image.height});
  m.tiles_x = std::max(1, image.width / m.tile_size);
  m.tiles_y = std::max(1, image.height / m.tile_size);
  const std::size_t ntiles = static_cast<std::size_t>(m.tiles_x) * m.tiles_y;
  m.level.assign(ntiles, 0.0f);
  m.noise.assign(ntiles, 0.0f);
  m.pixel_noise.assign(ntiles, 0.0f);
  std::vector<float> tile_count(ntiles, 0.0f);  // samples kept per tile
  bool integer_valued = true;                   // every sample an integer (quantised data)
  // The samples of a tile: rows and columns from sample_step / 2 on, every sample_step-th
  // (the last tile row/column takes the remainder of the image).
  const int first = o.sample_step / 2;
  auto sampled = [&](int lo, int hi) {
    return hi > lo + first ? (hi - lo - first + o.sample_step - 1) / o.sample_step : 0;
  };
  std::size_t total_samples = 0;
  for (int ty = 0; ty < m.tiles_y; ++ty) {
    const int y0 = ty * m.tile_size, y1 = ty == m.tiles_y - 1 ? image.height : y0 + m.tile_size;
    for (int tx = 0; tx < m.tiles_x; ++tx) {
      const int x0 = tx * m.tile_size, x1 = tx == m.tiles_x - 1 ? image.width : x0 + m.tile_size;
      total_samples +=
          static_cast<std::size_t>(sampled(y0, y1)) * static_cast<std::size_t>(sampled(x0, x1));
    }
  }
  // Global statistics from an evenly strided subset of at most kGlobalSamples of the finite
  // samples in tile order (the clipped median and MAD of 8192 samples are within ~1 % σ of
  // those of all), taken as the tiles are read.
  constexpr std::size_t kGlobalSamples = 8192;
  const std::size_t global_stride =
      total_samples > kGlobalSamples ? (total_samples + kGlobalSamples - 1) / kGlobalSamples : 1;
  std::size_t finite_seen = 0;
  std::vector<float> all;
  all.reserve(std::min(total_samples, kGlobalSamples + 1));
  std::vector<float> tile;
  std::vector<char> tile_valid(ntiles, 0);
  const float saturation = static_cast<float>(image.info.saturation);
  for (int ty = 0; ty < m.tiles_y; ++ty) {
    const int y0 = ty * m.tile_size;
    const int y1 = ty == m.tiles_y - 1 ? image.height : y0 + m.tile_size;
    for (int tx = 0; tx < m.tiles_x; ++tx) {
      const int x0 = tx * m.tile_size;
      const int x1 = tx == m.tiles_x - 1 ? image.width : x0 + m.tile_size;
      tile.resize(static_cast<std::size_t>(sampled(y0, y1)) *
                  static_cast<std::size_t>(sampled(x0, x1)));
      float* t = tile.data();
      std::size_t k = 0;
      for (int y = y0 + first; y < y1; y += o.sample_step) {
        const float* row = image.data.data() + static_cast<std::size_t>(y) * image.width;
        for (int x = x0 + first; x < x1; x += o.sample_step) t[k++] = row[x];
      }
      // One branch-free pass over the tile's samples (vectorised): saturated, non-finite and
      // non-integer ones. |v| < 2^23 is an integer iff rounding it to one (adding and then
      // subtracting 2^23, exact in IEEE single precision) returns it; from 2^23 on every
      // float is an integer; NaN and ∞ fail `a < 2^23` and count only as non-finite.
      int saturated = 0, invalid = 0, fractional = 0;  // int: the loop vectorises
      for (std::size_t i = 0; i < k; ++i) {
        const float v = t[i];
        const float a = std::fabs(v);
        saturated += v >= saturation;
        invalid += !(a <= 3.4028235e38f);
        const float rounded = (a + 8388608.0f) - 8388608.0f;
        fractional += (rounded != a) & (a < 8388608.0f);
      }
      integer_valued = integer_valued && fractional == 0;
      if (invalid > 0) {  // rare: drop the non-finite samples
        std::size_t kept = 0;
        for (std::size_t i = 0; i < k; ++i)
          if (std::isfinite(t[i])) t[kept++] = t[i];
        k = kept;
        tile.resize(k);
      }
      m.invalid_pixels += invalid;
      m.saturated_samples += saturated;
      m.samples += static_cast<long long>(k) + invalid;
      // The global subset: every global_stride-th finite sample.
      for (std::size_t i = (global_stride - finite_seen % global_stride) % global_stride; i < k;
           i += global_stride)
        all.push_back(t[i]);
      finite_seen += k;
      const std::size_t ti = static_cast<std::size_t>(ty) * m.tiles_x + tx;
      if (tile.size() >= 3) {
        RobustStats s = robust_stats(tile, o.clip_sigma, o.clip_iterations);
        m.level[ti] = static_cast<float>(quantized_level(s, fractional == 0));
        m.noise[ti] = static_cast<float>(s.sigma);
        m.pixel_noise[ti] = static_cast<float>(s.clipped_std > 0 ? s.clipped_std : s.sigma);
        tile_count[ti] = static_cast<float>(s.used);
        tile_valid[ti] = 1;
      }
    }
  }
  RobustStats g = robust_stats(all, o.clip_sigma, o.clip_iterations);
  m.global_level = quantized_level(g, integer_valued);
  m.global_noise = g.sigma;
  // Tiles without enough valid samples take the global values.
  for (std::size_t i = 0; i < ntiles; ++i)
    if (!tile_valid[i]) {
      m.level[i] = static_cast<float>(g.median);
      m.noise[i] = static_cast<float>(g.sigma);
      m.pixel_noise[i] = static_cast<float>(g.clipped_std > 0 ? g.clipped_std : g.sigma);
      tile_count[i] = static_cast<float>(g.used);
    }
  if (o.median_filter && ntiles > 1) {
    auto filter = [&](std::vector<float>& grid) {
      std::vector<float> out(grid.size());
      float window[9];
      for (int ty = 0; ty < m.tiles_y; ++ty)
        for (int tx = 0; tx < m.tiles_x; ++tx) {
          // Beyond the grid: point reflection about the border tile, g(−1) = 2g(0) − g(1),
          // which keeps a linear gradient unbiased at the borders.
          auto cell = [&](int u, int v) {
            return grid[static_cast<std::size_t>(v) * m.tiles_x + u];
          };
          auto ext = [&](int u, int v) {
            int uc = std::clamp(u, 0, m.tiles_x - 1), vc = std::clamp(v, 0, m.tiles_y - 1);
            int um = m.tiles_x > 1 ? 2 * uc - u : uc, vm = m.tiles_y > 1 ? 2 * vc - v : vc;
            um = std::clamp(um, 0, m.tiles_x - 1);
            vm = std::clamp(vm, 0, m.tiles_y - 1);
            // Inside the grid this is g(u, v); outside, the reflection in each direction.
            return 3 * cell(uc, vc) - cell(um, vc) - cell(uc, vm);
          };
          std::size_t n = 0;
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) window[n++] = ext(tx + dx, ty + dy);
          out[static_cast<std::size_t>(ty) * m.tiles_x + tx] = median_of_9(window);
        }
      grid.swap(out);
    };
    filter(m.level);
    filter(m.noise);
    filter(m.pixel_noise);
  }
  if (integer_valued && o.quantized_noise_floor > 0 && !all.empty()) {
    const float noise_floor = static_cast<float>(o.quantized_noise_floor);
    for (float& s : m.noise) s = std::max(s, noise_floor);
    m.global_noise = std::max(m.global_noise, o.quantized_noise_floor);
  }
  // The rounding of a star's pixels, whose values vary continuously over the aperture, is
  // noise of 1/12 ADU² even where the sky rounds to one value (σ measured 0): without this
  // floor the centroid errors fell back to the detection noise above (paper preset at 40 dB:
  // measured / predicted attitude error 0.64).
  if (integer_valued && !all.empty()) {
    const float rounding = static_cast<float>(std::sqrt(1.0 / 12.0));
    for (float& s : m.pixel_noise) s = std::max(s, rounding);
  }
  // Error of the level (background.h): the median of n samples has variance (π/2)σ²/n, the
  // 3 × 3 median filter divides it by ≈ 9·2/π; integer data add the median's rounding.
  m.level_error.assign(ntiles, 0.0f);
  const double filter_gain = o.median_filter && ntiles > 1 ? 9 * 2 / M_PI : 1.0;
  const double quantum2 = integer_valued && !all.empty() ? 1.0 / 12.0 : 0.0;
  for (std::size_t i = 0; i < ntiles; ++i) {
    const double sd = m.pixel_noise[i];
    const double n = std::max(1.0f, tile_count[i]);
    m.level_error[i] =
        static_cast<float>(std::sqrt(M_PI / 2 * sd * sd / (n * filter_gain) + quantum2));
  }
  m.build_lookup();
  return m;
}

namespace {

// Tile-grid coordinate of pixel coordinate p: tile centres at (i + 0.5)·tile - 0.5, the
// last tile possibly wider (centre at the middle of its extent).
inline double grid_coord(double p, int tiles, int tile, int extent) {
  if (tiles <= 1) return 0;
  const double first = 0.5 * tile - 0.5;
  const double last_centre = 0.5 * ((tiles - 1) * tile + extent) - 0.5;
  if (p <= first) return 0;
  if (p >= last_centre) return tiles - 1;
  const double before_last = (tiles - 2 + 0.5) * tile - 0.5;
  if (p <= before_last) return (p - first) / tile;
  return (tiles - 2) + (p - before_last) / (last_centre - before_last);
}

// out[x] = c[i] + frac[x]·(c[i + 1] − c[i]) with i = index[x], one segment of equal i at a
// time (contiguous, vectorised loops; an AVX2 copy where GCC can dispatch at load time, the
// same operations without FMA, so bit-identical results).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
__attribute__((target_clones("avx2", "default")))
#endif
void interpolate_segments(const float* __restrict c, const int* index,
                          const float* __restrict frac, const int* begin, std::size_t nbegin,
                          float* __restrict out) {
  for (std::size_t s = 0; s + 1 < nbegin; ++s) {
    const int x0 = begin[s], x1 = begin[s + 1];
    const int ix = index[x0];
    const float c0 = c[ix], dc = c[ix + 1] - c[ix];
    for (int x = x0; x < x1; ++x) out[x] = c0 + frac[x] * dc;
  }
}

}  // namespace

double BackgroundMap::interpolate(const std::vector<float>& grid, double x, double y) const {
  if (grid.empty()) return 0;
  const double gx = grid_coord(x, tiles_x, tile_size, width);
  const double gy = grid_coord(y, tiles_y, tile_size, height);
  const int ix = std::min(static_cast<int>(gx), std::max(0, tiles_x - 2));
  const int iy = std::min(static_cast<int>(gy), std::max(0, tiles_y - 2));
  const double fx = tiles_x > 1 ? gx - ix : 0, fy = tiles_y > 1 ? gy - iy : 0;
  const int ix1 = std::min(ix + 1, tiles_x - 1), iy1 = std::min(iy + 1, tiles_y - 1);
  auto g = [&](int u, int v) { return grid[static_cast<std::size_t>(v) * tiles_x + u]; };
  return (1 - fy) * ((1 - fx) * g(ix, iy) + fx * g(ix1, iy)) +
         fy * ((1 - fx) * g(ix, iy1) + fx * g(ix1, iy1));
}

void BackgroundMap::build_lookup() {
  x_index.assign(static_cast<std::size_t>(std::max(0, width)), 0);
  x_frac.assign(static_cast<std::size_t>(std::max(0, width)), 0.0f);
  x_segment_begin.clear();
  if (tiles_x <= 1) return;
  for (int x = 0; x < width; ++x) {
    const double gx = grid_coord(x, tiles_x, tile_size, width);
    const int ix = std::min(static_cast<int>(gx), tiles_x - 2);
    x_index[x] = ix;
    x_frac[x] = static_cast<float>(gx - ix);
  }
  x_segment_begin.clear();
  for (int x = 0; x < width; ++x)
    if (x == 0 || x_index[x] != x_index[x - 1]) x_segment_begin.push_back(x);
  x_segment_begin.push_back(width);
}

void BackgroundMap::row_profile(const std::vector<float>& grid, int y, float* c) const {
  const double gy = grid_coord(y, tiles_y, tile_size, height);
  const int iy = std::min(static_cast<int>(gy), std::max(0, tiles_y - 2));
  const double fy = tiles_y > 1 ? gy - iy : 0;
  const int iy1 = std::min(iy + 1, tiles_y - 1);
  for (int tx = 0; tx < tiles_x; ++tx)
    c[tx] = static_cast<float>((1 - fy) * grid[static_cast<std::size_t>(iy) * tiles_x + tx] +
                               fy * grid[static_cast<std::size_t>(iy1) * tiles_x + tx]);
}

void BackgroundMap::row(const std::vector<float>& grid, int y, float* out) const {
  if (grid.empty()) {
    std::fill(out, out + width, 0.0f);
    return;
  }
  // Column profile at the tile centres of this row, then linear in x between them.
  float col[1024];
  std::vector<float> big;
  float* c = col;
  if (tiles_x > 1024) {
    big.resize(tiles_x);
    c = big.data();
  }
  row_profile(grid, y, c);
  if (tiles_x == 1) {
    std::fill(out, out + width, c[0]);
    return;
  }
  if (static_cast<int>(x_index.size()) == width && !x_segment_begin.empty()) {
    // Segment by segment (one pair of tile centres each): a contiguous, vectorisable loop.
    interpolate_segments(c, x_index.data(), x_frac.data(), x_segment_begin.data(),
                         x_segment_begin.size(), out);
    return;
  }
  for (int x = 0; x < width; ++x) {
    const double gx = grid_coord(x, tiles_x, tile_size, width);
    const int ix = std::min(static_cast<int>(gx), tiles_x - 2);
    const float fx = static_cast<float>(gx - ix);
    out[x] = c[ix] + fx * (c[ix + 1] - c[ix]);
  }
}

}  // namespace startrail
