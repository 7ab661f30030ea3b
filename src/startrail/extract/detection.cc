#include "startrail/extract/detection.h"

#include <fmt/format.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <numeric>

#include "startrail/core/error.h"

namespace startrail {

namespace {

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

void unite(std::vector<int>& parent, int a, int b) {
  a = find_root(parent, a);
  b = find_root(parent, b);
  if (a == b) return;
  if (a < b)
    parent[b] = a;
  else
    parent[a] = b;
}

struct LocalMax {
  int x, y;
  float value;
};

bool is_blended(const Image& image, const Component& c, const DetectionOptions& o) {
  if (c.pixels < 5) return false;
  std::vector<LocalMax> maxima;
  for (const PixelRun& r : c.runs)
    for (int x = r.x0; x < r.x1; ++x) {
      const float v = image.at(x, r.y);
      bool is_max = true;
      for (int dy = -1; dy <= 1 && is_max; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          int u = x + dx, w = r.y + dy;
          if (u < 0 || w < 0 || u >= image.width || w >= image.height) continue;
          const float n = image.at(u, w);
          // Ties: only the first in raster order counts as the maximum.
          if (n > v || (n == v && (dy < 0 || (dy == 0 && dx < 0)))) {
            is_max = false;
            break;
          }
        }
      if (is_max) maxima.push_back({x, r.y, v});
    }
  if (maxima.size() < 2) return false;
  std::sort(maxima.begin(), maxima.end(),
            [](const LocalMax& a, const LocalMax& b) { return a.value > b.value; });
  if (maxima.size() > 16) maxima.resize(16);
  const LocalMax& main = maxima[0];
  for (std::size_t i = 1; i < maxima.size(); ++i) {
    const LocalMax& m = maxima[i];
    const double h = m.value - c.background;
    if (h < o.sigma_k * c.noise) continue;
    const double dx = main.x - m.x, dy = main.y - m.y;
    const double dist = std::hypot(dx, dy);
    if (dist < o.deblend_min_separation) continue;
    const int steps = static_cast<int>(std::ceil(dist));
    double lowest = m.value;
    for (int s = 1; s < steps; ++s) {
      const double t = static_cast<double>(s) / steps;
      const int px = static_cast<int>(std::lround(m.x + t * dx));
      const int py = static_cast<int>(std::lround(m.y + t * dy));
      lowest = std::min(lowest, static_cast<double>(image.at(px, py)));
    }
    const double dip = m.value - lowest;
    if (dip > std::max(o.deblend_contrast_sigma * c.noise, o.deblend_contrast_fraction * h))
      return true;
  }
  return false;
}

struct FilterName {
  DetectionFilter filter;
  std::string_view name;
};
constexpr FilterName kFilters[] = {{DetectionFilter::kNone, "none"},
                                   {DetectionFilter::kPsf, "psf"}};

// The per-pixel kernels below are compiled three times where GCC can dispatch at load time
// (x86-64: AVX-512, AVX2 and the baseline); the arithmetic is the same IEEE operations in
// the same order in all (no FMA contraction: -ffp-contract=off for this library, as the
// AVX-512 target has FMA), so the results are bit-identical on every CPU. AVX-512 halves
// the instructions per pixel: 1.45 → 1.20 ms per frame (median, bench frame, loaded machine).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define STARTRAIL_PIXEL_KERNEL __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define STARTRAIL_PIXEL_KERNEL
#endif

// A row of a BackgroundMap grid (level, or a threshold grid), read pixel by pixel with the
// same float operations as BackgroundMap::row (so bit-identical to it) instead of being
// stored: c[i] + frac[x]·(c[i + 1] − c[i]), i = x_index[x], from the row's tile-centre
// profile c. Within a segment (columns of equal i) the value is monotone in x (frac is, and
// rounding is monotone), so the smaller of its end values bounds it from below: the
// threshold scan compares pixels with that one number and computes the exact threshold
// only at pixels above it. Needs the map's lookup (BackgroundMap::build_lookup).
class MapRow {
 public:
  // with_minima: also the segments' lower bounds (for a threshold map; not for the level).
  MapRow(const BackgroundMap& bg, const std::vector<float>& grid, bool with_minima = true)
      : bg_(bg),
        grid_(grid),
        c_(static_cast<std::size_t>(bg.tiles_x) + 1),
        with_minima_(with_minima) {
    if (bg.x_segment_begin.empty())  // one tile column: one segment, constant
      segments_ = {0, bg.width};
    else
      segments_ = bg.x_segment_begin;
    segment_min_.resize(segments_.size() - 1);
  }
  void set_row(int y) {
    bg_.row_profile(grid_, y, c_.data());
    if (bg_.tiles_x == 1) c_[1] = c_[0];  // c0 + frac·0 = c0
    if (!with_minima_) return;
    row_min_ = INFINITY;
    for (std::size_t s = 0; s + 1 < segments_.size(); ++s) {
      segment_min_[s] = std::min(at(segments_[s]), at(segments_[s + 1] - 1));
      row_min_ = std::min(row_min_, segment_min_[s]);
    }
  }
  float at(int x) const {
    const int i = bg_.x_index[static_cast<std::size_t>(x)];
    return c_[i] + bg_.x_frac[static_cast<std::size_t>(x)] * (c_[i + 1] - c_[i]);
  }
  const float* profile() const { return c_.data(); }
  const std::vector<int>& segments() const { return segments_; }  // begins, then width
  float segment_min(std::size_t s) const { return segment_min_[s]; }
  float row_min() const { return row_min_; }  // a lower bound of the whole row

 private:
  const BackgroundMap& bg_;
  const std::vector<float>& grid_;
  std::vector<float> c_;
  std::vector<int> segments_;
  std::vector<float> segment_min_;
  float row_min_ = INFINITY;
  bool with_minima_;
};

// First x in [x, end) with row[x] > t (NaN never is), or end. Blocks of 16 pixels are tested
// at once: the common case (background) is one vector compare per block.
// (GCC vector extensions: GCC 12 does not vectorise a loop with an early exit.)
STARTRAIL_PIXEL_KERNEL
int next_above(const float* __restrict row, float t, int x, int end) {
  typedef float Floats8 __attribute__((vector_size(32)));
  typedef int Ints8 __attribute__((vector_size(32)));
  const Floats8 tv = {t, t, t, t, t, t, t, t};
  while (x + 16 <= end) {
    Floats8 a, b;
    std::memcpy(&a, row + x, sizeof a);
    std::memcpy(&b, row + x + 8, sizeof b);
    const Ints8 above = (a > tv) | (b > tv);
    std::uint64_t lanes[4];
    std::memcpy(lanes, &above, sizeof lanes);
    if (lanes[0] | lanes[1] | lanes[2] | lanes[3]) break;
    x += 16;
  }
  while (x < end && !(row[x] > t)) ++x;
  return x;
}

// Runs of one row above its threshold, appended to `runs` and joined (8-connectivity) with
// the previous row's runs [prev_begin, prev_end).
class RunCollector {
 public:
  explicit RunCollector(bool keep_values) : keep_values_(keep_values) {
    runs.reserve(1024);
    parent.reserve(1024);
  }
  // row[0..w) against the threshold row t: pixels with row[x] > t.at(x) (NaN never is).
  void add_row(int y, int w, const float* row, const MapRow& t) {
    const std::size_t cur_begin = runs.size();
    const std::vector<int>& seg = t.segments();
    std::size_t s = 0;
    int x = 0;
    while (x < w) {
      while (seg[s + 1] <= x) ++s;
      const int end = seg[s + 1];
      x = next_above(row, t.segment_min(s), x, end);
      if (x >= end) continue;  // the next segment
      if (!(row[x] > t.at(x))) {
        ++x;
        continue;
      }
      const int x0 = x;
      while (x < w && row[x] > t.at(x)) ++x;
      runs.push_back({y, x0, x});
      parent.push_back(static_cast<int>(runs.size() - 1));
      if (keep_values_) {
        value_begin.push_back(values.size());
        values.insert(values.end(), row + x0, row + x);
      }
    }
    const std::size_t cur_end = runs.size();
    // 8-connectivity with the previous row: [a.x0, a.x1) and [b.x0, b.x1) touch if
    // a.x0 <= b.x1 and b.x0 <= a.x1.
    std::size_t p = prev_begin_;
    for (std::size_t c = cur_begin; c < cur_end; ++c) {
      while (p < prev_end_ && runs[p].x1 < runs[c].x0) ++p;
      for (std::size_t q = p; q < prev_end_ && runs[q].x0 <= runs[c].x1; ++q)
        unite(parent, static_cast<int>(c), static_cast<int>(q));
    }
    prev_begin_ = cur_begin;
    prev_end_ = cur_end;
  }
  // A row with no pixel above its threshold: what add_row does for it, without the scan.
  void add_empty_row() { prev_begin_ = prev_end_ = runs.size(); }

  std::vector<PixelRun> runs;
  std::vector<int> parent;
  std::vector<float> values;             // thresholded-image values of the run pixels
  std::vector<std::size_t> value_begin;  // per run, its first value in `values`

 private:
  bool keep_values_;
  std::size_t prev_begin_ = 0, prev_end_ = 0;
};

// out[x] = g0·t0[x] + Σ_{k=1..r} g_k·(t_{2k}[x] + t_{2k+1}[x]) (taps[2k] and taps[2k+1]
// the two sides at distance k; taps[1] unused). One pass with the taps unrolled for the
// common radii (σ ≤ 1.33 px), tap by tap otherwise. `out` never aliases a tap row.
template <int R>
[[gnu::always_inline]] inline void symmetric_taps_fixed(const float* g, const float* const* t,
                                                        float* __restrict out, int w) {
  const float* __restrict c = t[0];
  const float* __restrict lo[R];
  const float* __restrict hi[R];
  for (int k = 1; k <= R; ++k) lo[k - 1] = t[2 * k], hi[k - 1] = t[2 * k + 1];
  for (int x = 0; x < w; ++x) {
    float v = g[0] * c[x];
    for (int k = 1; k <= R; ++k) v += g[k] * (lo[k - 1][x] + hi[k - 1][x]);
    out[x] = v;
  }
}

// symmetric_taps, also telling whether some out[x] > t_min (NaN never is): one compare per
// pixel while the value is in a register, instead of a scan of the stored row, which is
// then needed only for the few rows with a pixel above the row's lowest threshold.
template <int R>
[[gnu::always_inline]] inline bool symmetric_taps_above_fixed(const float* g, const float* const* t,
                                                              float* __restrict out, int w,
                                                              float t_min) {
  const float* __restrict c = t[0];
  const float* __restrict lo[R];
  const float* __restrict hi[R];
  for (int k = 1; k <= R; ++k) lo[k - 1] = t[2 * k], hi[k - 1] = t[2 * k + 1];
  int above = 0;
  for (int x = 0; x < w; ++x) {
    float v = g[0] * c[x];
    for (int k = 1; k <= R; ++k) v += g[k] * (lo[k - 1][x] + hi[k - 1][x]);
    out[x] = v;
    above |= v > t_min;
  }
  return above != 0;
}

// The vertical pass for two output rows at once, y (out0) and y + 1 (out1), from the rows
// t[0..2R+1] = y − R .. y + 1 + R: each value the same operations as symmetric_taps_above,
// with 2R + 2 row loads per two outputs instead of 2 × (2R + 1) (the ring of rows does not
// fit in L1). above[i]: some out_i[x] > t_min[i].
template <int R>
[[gnu::always_inline]] inline void symmetric_taps_above_pair_fixed(
    const float* g, const float* const* t, float* __restrict out0, float* __restrict out1, int w,
    const float* t_min, bool* above) {
  const float* __restrict row[2 * R + 2];
  for (int i = 0; i < 2 * R + 2; ++i) row[i] = t[i];
  const float t0 = t_min[0], t1 = t_min[1];
  int a0 = 0, a1 = 0;
  for (int x = 0; x < w; ++x) {
    float v0 = g[0] * row[R][x];
    for (int k = 1; k <= R; ++k) v0 += g[k] * (row[R - k][x] + row[R + k][x]);
    float v1 = g[0] * row[R + 1][x];
    for (int k = 1; k <= R; ++k) v1 += g[k] * (row[R + 1 - k][x] + row[R + 1 + k][x]);
    out0[x] = v0;
    out1[x] = v1;
    a0 |= v0 > t0;
    a1 |= v1 > t1;
  }
  above[0] = a0 != 0;
  above[1] = a1 != 0;
}

void symmetric_taps(const float* g, int r, const float* const* t, float* __restrict out, int w);
bool symmetric_taps_above(const float* g, int r, const float* const* t, float* __restrict out,
                          int w, float t_min);

// Returns false (nothing written) for radii without a fixed version.
STARTRAIL_PIXEL_KERNEL
bool symmetric_taps_above_pair(const float* g, int r, const float* const* t, float* __restrict out0,
                               float* __restrict out1, int w, const float* t_min, bool* above) {
  switch (r) {
    case 1:
      return symmetric_taps_above_pair_fixed<1>(g, t, out0, out1, w, t_min, above), true;
    case 2:
      return symmetric_taps_above_pair_fixed<2>(g, t, out0, out1, w, t_min, above), true;
    case 3:
      return symmetric_taps_above_pair_fixed<3>(g, t, out0, out1, w, t_min, above), true;
    case 4:
      return symmetric_taps_above_pair_fixed<4>(g, t, out0, out1, w, t_min, above), true;
    default:
      return false;
  }
}

STARTRAIL_PIXEL_KERNEL
bool symmetric_taps_above(const float* g, int r, const float* const* t, float* __restrict out,
                          int w, float t_min) {
  switch (r) {
    case 1:
      return symmetric_taps_above_fixed<1>(g, t, out, w, t_min);
    case 2:
      return symmetric_taps_above_fixed<2>(g, t, out, w, t_min);
    case 3:
      return symmetric_taps_above_fixed<3>(g, t, out, w, t_min);
    case 4:
      return symmetric_taps_above_fixed<4>(g, t, out, w, t_min);
    default:
      break;
  }
  symmetric_taps(g, r, t, out, w);
  return true;  // the scan decides
}

STARTRAIL_PIXEL_KERNEL
void symmetric_taps(const float* g, int r, const float* const* t, float* __restrict out, int w) {
  switch (r) {
    case 1:
      return symmetric_taps_fixed<1>(g, t, out, w);
    case 2:
      return symmetric_taps_fixed<2>(g, t, out, w);
    case 3:
      return symmetric_taps_fixed<3>(g, t, out, w);
    case 4:
      return symmetric_taps_fixed<4>(g, t, out, w);
    default:
      break;
  }
  for (int x = 0; x < w; ++x) out[x] = g[0] * t[0][x];
  for (int k = 1; k <= r; ++k) {
    const float* __restrict a = t[2 * k];
    const float* __restrict b = t[2 * k + 1];
    const float gk = g[k];
    for (int x = 0; x < w; ++x) out[x] += gk * (a[x] + b[x]);
  }
}

// dst[x] = src[x] − level(x), non-finite differences (non-finite pixels) as 0 (background);
// level(x) = c[i] + frac[x]·(c[i + 1] − c[i]) segment by segment, the operations of
// BackgroundMap::row, fused here so the level row is not stored and read back.
STARTRAIL_PIXEL_KERNEL
void subtract_level(const float* __restrict src, const float* __restrict c,
                    const int* __restrict begin, std::size_t nbegin, const int* __restrict index,
                    const float* __restrict frac, float* __restrict dst) {
  for (std::size_t s = 0; s + 1 < nbegin; ++s) {
    const int x0 = begin[s], x1 = begin[s + 1];
    const int ix = index[x0];
    const float c0 = c[ix], dc = c[ix + 1] - c[ix];
    for (int x = x0; x < x1; ++x) {
      const float d = src[x] - (c0 + frac[x] * dc);
      dst[x] = std::fabs(d) <= FLT_MAX ? d : 0.0f;
    }
  }
}

// Noise correlated between neighbouring pixels (JPEG blocks, demosaicing, a resampled
// frame) passes the matched filter far more than white noise of the same σ: the derived σ_f
// is then too small and the threshold lets noise peaks through by the thousand (measured,
// data/real Alt40 bicubically upsampled ×2: 6,763 points instead of 293; ×3.9 to 4000 px:
// 41,180). So σ_f is also measured: the filtered value at up to 1,024 pixels spread over the
// frame, in units of the derived local σ_f; the robust σ (1.4826·MAD) of these is the ratio
// returned. White noise gives 1 (±0.04 for 1,024 samples; stars are few of them and the MAD
// ignores them; data/real: below 1.15); the caller applies it only above kCorrelatedNoiseMin
// so frames of white noise keep their threshold bit for bit. The measure also holds the
// background map's own error (a level off by a fraction of σ passes the filter whole), which
// makes false detections just the same.
// Skewed noise: an 8-bit frame with a tone curve (sRGB, gamma 1/2.2) on a dark sky has
// clipped pixel noise with a long tail below the level (the curve is steepest at black), so
// the median-based level sits above the filtered noise's centre, and the low tail widens the
// two-sided σ. LOST's lost_0.png stretched to sRGB: the samples' median m = −0.90, MAD ratio
// 1.30, σ of the lower half 1.35, of the upper 1.19, upper tail (97.7th percentile) 1.08, all
// in derived σ_f: the MAD raised the threshold by 30 % where noise peaks must climb 5 σ_upper
// above m, 5.05 derived σ_f from the level. So the factor is at most (m + k·s)/k, s the larger
// of the MAD ratio and the upper tail's σ, and never below 1: the bound lowers the threshold
// only where the measured centre and upper tail allow it (m < 0). lost_0 / lost_2 sRGB: 20 /
// 48 → 25 / 56 points (the derived threshold); 10 simulated frames (paper preset, physical
// noise, V < 8: 199 stars; sky at 25 of 255, σ 13): 84 ± 6 → 94 ± 5 stars matched of the
// 150 ± 4 the linear 8-bit frames give, 0 false either way; JPEG q60, ×2 bicubic frames
// unchanged. Not taken: the σ of the upper half alone (84.13th percentile less the median;
// 97 ± 7 stars): noisier than the MAD, it raised the threshold of lens-distorted and
// lit-foreground variants (tools/solve_robustness.py lost_2 barrel1%: 95 → 81 stars;
// Alt60 fg_bright no longer solved). Nor a bound with s the MAD ratio alone, or the upper
// half's σ (101 ± 4 stars): on the default scenario's integer frames (m ≈ −0.3, MAD ratio
// 1.1–1.35, the ramp below) they lowered the threshold where the upper tail is wider than
// the MAD: 24 and 21 noise peaks in 600 frames (demo, 5 seeds; 83 with (m + k·s)/k put
// through the ramp) against 19; with the upper tail in s, the same 19.
// The samples are read off the filter pass's own output rows as they are made (a lattice of
// up to 32 × 32 pixels, each lattice row's columns shifted by 3 px more than the last, so an
// 8-px block grid is sampled in every phase); a frame whose ratio exceeds the minimum is
// filtered again with the raised threshold. Convolving the samples apart from the pass, at
// pixels not yet in the cache, cost +0.05 ms per 1024² frame (BM_ExtractCog 0.90 → 0.95).
constexpr double kCorrelatedNoiseMin = 1.15;
// The factor applied to the derived σ_f: 1 up to kCorrelatedNoiseMin (white noise keeps its
// threshold bit for bit), the measured ratio from kCorrelatedNoiseFull on, linear between:
// frames of one sequence measure either side of the cut (10 frames of the default simulated
// scenario: 1.0–1.28), and a cut alone made their threshold jump by 15 % from one to the next.
constexpr double kCorrelatedNoiseFull = 1.3;
double applied_noise_factor(double ratio) {
  if (!(ratio > kCorrelatedNoiseMin)) return 1;
  if (ratio >= kCorrelatedNoiseFull) return ratio;
  return 1 + (ratio - kCorrelatedNoiseMin) * (kCorrelatedNoiseFull - 1) /
                 (kCorrelatedNoiseFull - kCorrelatedNoiseMin);
}
class FilteredNoiseSampler {
 public:
  FilteredNoiseSampler(const BackgroundMap& bg, int w, int h, int r, double noise_factor) {
    if (w < 2 * r + 8 || h < 2 * r + 8) return;
    const int inner_w = w - 2 * r, inner_h = h - 2 * r;
    const int ny = std::min(32, inner_h / 4), nx = std::min(32, inner_w / 4);
    row_of_y_.assign(static_cast<std::size_t>(h), -1);
    for (int j = 0; j < ny; ++j) {
      const int y = r + static_cast<int>(static_cast<long long>(j) * inner_h / ny);
      row_of_y_[static_cast<std::size_t>(y)] = j;
      std::vector<Sample>& row = rows_.emplace_back();
      for (int i = 0; i < nx; ++i) {
        const int x =
            r + static_cast<int>((static_cast<long long>(i) * inner_w / nx + 3 * j) % inner_w);
        const double sigma_f = noise_factor * bg.noise_at(x, y);
        if (sigma_f > 0) row.push_back({x, 1.0 / sigma_f});
      }
    }
    ratios_.reserve(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny));
  }
  // Output row y of the filter pass.
  void sample(int y, const float* out) {
    if (row_of_y_.empty() || row_of_y_[static_cast<std::size_t>(y)] < 0) return;
    for (const Sample& s : rows_[static_cast<std::size_t>(row_of_y_[static_cast<std::size_t>(y)])])
      ratios_.push_back(static_cast<float>(out[s.x] * s.inv_sigma_f));
  }
  // Measured / derived σ_f (the samples' robust σ, 1.4826·MAD), their median and the σ of
  // their upper tail, half the 97.725th percentile less the median (2σ for a Gaussian), all
  // in derived σ_f (1, 0, 1 with too few samples).
  struct Measure {
    double ratio = 1;
    double median = 0;  // the filtered background's centre relative to the level
    double upper_tail = 1;
  };
  Measure measure() {
    if (ratios_.size() < 64) return {};
    const std::size_t n = ratios_.size(), mid = n / 2;
    const auto at = [&](std::size_t i) { return ratios_.begin() + static_cast<std::ptrdiff_t>(i); };
    std::nth_element(ratios_.begin(), at(mid), ratios_.end());
    Measure r;
    r.median = ratios_[mid];
    // After the median's partition the upper order statistics are all in (mid, n).
    const std::size_t tail =
        std::min(n - 1, mid + 1 + static_cast<std::size_t>(0.47725 * static_cast<double>(n)));
    std::nth_element(at(mid + 1), at(tail), ratios_.end());
    r.upper_tail = (ratios_[tail] - r.median) / 2;
    for (float& v : ratios_) v = static_cast<float>(std::abs(v - r.median));
    std::nth_element(ratios_.begin(), at(mid), ratios_.end());
    r.ratio = 1.4826 * ratios_[mid];
    return r;
  }

 private:
  struct Sample {
    int x;
    double inv_sigma_f;
  };
  std::vector<int> row_of_y_;  // lattice row of each image row, −1 for none
  std::vector<std::vector<Sample>> rows_;
  std::vector<float> ratios_;
};

// Matched filter, streamed row by row: the background-subtracted rows are convolved along x
// into a ring of 2r+1 rows, the ring along y into `out`, which is then thresholded. All
// scratch is allocated once per call (thread-local, reused across calls).
void filtered_rows(const Image& image, const BackgroundMap& bg, const std::vector<float>& g,
                   const std::vector<float>& thr_grid, RunCollector& collect,
                   FilteredNoiseSampler* sampler) {
  const int w = image.width, h = image.height;
  const int r = static_cast<int>(g.size() / 2);
  const int n = 2 * r + 2;  // ring rows: the 2r + 1 of an output row, and one more for pairs
  const std::size_t ws = static_cast<std::size_t>(w);
  thread_local std::vector<float> scratch;
  scratch.assign(ws * static_cast<std::size_t>(n + 4) + 2 * static_cast<std::size_t>(r), 0.0f);
  float* ring = scratch.data();  // n rows of w
  float* zero = ring + ws * n;   // a row of zeros (outside the image)
  float* out0 = zero + ws;       // filtered rows y, y + 1
  float* out1 = out0 + ws;
  float* padded = out1 + ws;       // w + 2r: r zeros, the row, r zeros
  const float* gc = g.data() + r;  // gc[-r..r]
  MapRow level(bg, bg.level, false), thr0(bg, thr_grid), thr1(bg, thr_grid);
  const std::vector<int>& seg = level.segments();
  std::vector<const float*> rows(static_cast<std::size_t>(n));
  std::vector<const float*> htaps(static_cast<std::size_t>(2 * r + 2)),
      vtaps(static_cast<std::size_t>(2 * r + 2));
  auto horizontal = [&](int y) {  // convolves row y along x into its ring slot
    level.set_row(y);
    const float* src = image.data.data() + static_cast<std::size_t>(y) * ws;
    // The next row into the cache ahead of use: a 1024-px row is one 4 KiB page, across
    // which the hardware prefetcher does not follow the stream.
    if (y + 1 < h)
      for (std::size_t i = 0; i < ws; i += 16) __builtin_prefetch(src + ws + i);
    float* s = padded + r;
    subtract_level(src, level.profile(), seg.data(), seg.size(), bg.x_index.data(),
                   bg.x_frac.data(), s);
    float* dst = ring + static_cast<std::size_t>(y % n) * ws;
    for (int k = 0; k <= r; ++k) htaps[2 * k] = s - k, htaps[2 * k + 1] = s + k;
    symmetric_taps(gc, r, htaps.data(), dst, w);
  };
  auto ring_row = [&](int yy) {
    return yy < 0 || yy >= h ? zero : ring + static_cast<std::size_t>(yy % n) * ws;
  };
  auto single = [&](int y, float* out, MapRow& thr) {  // output row y alone
    for (int k = 0; k <= r; ++k) {
      vtaps[2 * k] = ring_row(y - k);
      vtaps[2 * k + 1] = ring_row(y + k);
    }
    thr.set_row(y);
    const bool above = symmetric_taps_above(gc, r, vtaps.data(), out, w, thr.row_min());
    if (sampler) sampler->sample(y, out);
    if (above)
      collect.add_row(y, w, out, thr);
    else
      collect.add_empty_row();
  };
  int next = 0;  // the next row to filter along x
  for (int y = 0; y < h; y += 2) {
    for (; next < h && next <= y + 1 + r; ++next) horizontal(next);
    if (y + 1 >= h) {
      single(y, out0, thr0);
      break;
    }
    for (int k = -r; k <= r + 1; ++k) rows[static_cast<std::size_t>(k + r)] = ring_row(y + k);
    thr0.set_row(y);
    thr1.set_row(y + 1);
    const float t_min[2] = {thr0.row_min(), thr1.row_min()};
    bool above[2];
    if (!symmetric_taps_above_pair(gc, r, rows.data(), out0, out1, w, t_min, above)) {
      single(y, out0, thr0);
      single(y + 1, out1, thr1);
      continue;
    }
    if (sampler) sampler->sample(y, out0), sampler->sample(y + 1, out1);
    if (above[0])
      collect.add_row(y, w, out0, thr0);
    else
      collect.add_empty_row();
    if (above[1])
      collect.add_row(y + 1, w, out1, thr1);
    else
      collect.add_empty_row();
  }
}

}  // namespace

std::optional<DetectionFilter> parse_detection_filter(std::string_view name) {
  for (const auto& f : kFilters)
    if (f.name == name) return f.filter;
  return std::nullopt;
}

std::string_view detection_filter_name(DetectionFilter filter) {
  for (const auto& f : kFilters)
    if (f.filter == filter) return f.name;
  return "unknown";
}

std::string detection_filter_names() {
  std::string s;
  for (const auto& f : kFilters) {
    if (!s.empty()) s += '|';
    s += f.name;
  }
  return s;
}

std::vector<float> psf_filter_weights(double sigma) {
  if (!(sigma > 0) || !(sigma <= 50))
    throw Error(fmt::format("detection: filter_sigma must be in (0, 50] pixels, got {}", sigma));
  const int r = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> g(static_cast<std::size_t>(2 * r + 1));
  const double k = 1.0 / (std::sqrt(2.0) * sigma);
  double sum = 0;
  for (int i = -r; i <= r; ++i) {
    const double v = 0.5 * (std::erf((i + 0.5) * k) - std::erf((i - 0.5) * k));
    g[static_cast<std::size_t>(i + r)] = v;
    sum += v;
  }
  std::vector<float> out(g.size());
  for (std::size_t i = 0; i < g.size(); ++i) out[i] = static_cast<float>(g[i] / sum);
  return out;
}

double psf_filter_noise_factor(double sigma) {
  double s2 = 0;
  for (float v : psf_filter_weights(sigma)) s2 += static_cast<double>(v) * v;
  return s2;
}

DetectionResult detect_components(const Image& image, const BackgroundMap& bg,
                                  const DetectionOptions& o) {
  if (!(o.sigma_k > 0))
    throw Error(fmt::format("detection: sigma_k must be > 0, got {}", o.sigma_k));
  if (o.min_pixels < 1)
    throw Error(fmt::format("detection: min_pixels must be >= 1, got {}", o.min_pixels));
  if (o.max_pixels < o.min_pixels)
    throw Error(
        fmt::format("detection: max_pixels ({}) < min_pixels ({})", o.max_pixels, o.min_pixels));
  DetectionResult result;
  if (image.empty()) return result;
  if (bg.width != image.width || bg.height != image.height)
    throw Error(fmt::format("detection: background map is {}x{}, image {}x{}", bg.width, bg.height,
                            image.width, image.height));
  const int w = image.width, h = image.height;
  const bool psf = o.filter == DetectionFilter::kPsf;
  if (psf && !(o.measure_fraction >= 0 && o.measure_fraction < 1))
    throw Error(
        fmt::format("detection: measure_fraction must be in [0, 1), got {}", o.measure_fraction));
  // Threshold grid: bilinear interpolation is linear, so interpolating level + k·σ per tile
  // equals level + k·σ of the interpolated maps; one row pass instead of three. For the
  // filtered image (background already subtracted): k·σ_f = k·factor·σ.
  // The row readers need the map's column lookup; a map made by hand may lack it.
  BackgroundMap with_lookup;
  const BackgroundMap* map = &bg;
  if (bg.x_index.size() != static_cast<std::size_t>(w) ||
      (bg.tiles_x > 1 && bg.x_segment_begin.empty())) {
    with_lookup = bg;
    with_lookup.build_lookup();
    map = &with_lookup;
  }
  std::vector<float> thr_grid(bg.level.size());
  double noise_factor = 1;
  RunCollector collect(psf);
  if (psf) {
    const std::vector<float> g = psf_filter_weights(o.filter_sigma);
    noise_factor = psf_filter_noise_factor(o.filter_sigma);
    auto set_threshold = [&] {
      for (std::size_t i = 0; i < thr_grid.size(); ++i)
        thr_grid[i] = static_cast<float>(o.sigma_k * noise_factor) * bg.noise[i];
    };
    set_threshold();
    std::optional<FilteredNoiseSampler> sampler;
    if (o.measure_filtered_noise)
      sampler.emplace(*map, w, h, static_cast<int>(g.size() / 2), noise_factor);
    filtered_rows(image, *map, g, thr_grid, collect, sampler ? &*sampler : nullptr);
    const FilteredNoiseSampler::Measure m =
        sampler ? sampler->measure() : FilteredNoiseSampler::Measure{};
    if (m.ratio > kCorrelatedNoiseMin) {  // correlated noise: again, at the raised σ_f
      result.correlated_noise_ratio = m.ratio;
      // No higher than k σ above the samples' median, σ the larger of the robust σ and the
      // upper tail's (see "Skewed noise"); never below the derived.
      const double above_median = std::max(m.ratio, m.upper_tail) + m.median / o.sigma_k;
      const double factor = std::max(1.0, std::min(applied_noise_factor(m.ratio), above_median));
      if (factor > 1) {
        noise_factor *= factor;
        set_threshold();
        collect = RunCollector(psf);
        filtered_rows(image, *map, g, thr_grid, collect, nullptr);
      }
    }
    result.filtered_noise = noise_factor * bg.global_noise;
  } else {
    for (std::size_t i = 0; i < thr_grid.size(); ++i)
      thr_grid[i] = bg.level[i] + static_cast<float>(o.sigma_k) * bg.noise[i];
    MapRow thr(*map, thr_grid);
    for (int y = 0; y < h; ++y) {
      thr.set_row(y);
      collect.add_row(y, w, image.data.data() + static_cast<std::size_t>(y) * w, thr);
    }
  }
  std::vector<PixelRun>& runs = collect.runs;
  std::vector<int>& parent = collect.parent;
  if (runs.empty()) return result;
  // Group runs by root (roots are the smallest index of their set: raster order).
  const int nruns = static_cast<int>(runs.size());
  std::vector<int> label(static_cast<std::size_t>(nruns), -1);
  std::vector<int> root_to_component(static_cast<std::size_t>(nruns), -1);
  std::vector<Component> all;
  for (int i = 0; i < nruns; ++i) {
    const int r = find_root(parent, i);
    if (root_to_component[r] < 0) {
      root_to_component[r] = static_cast<int>(all.size());
      all.emplace_back();
    }
    label[i] = root_to_component[r];
  }
  // Runs of each component (raster order), its pixel count and, for the filtered image,
  // its filtered peak.
  std::vector<std::vector<int>> members(all.size());
  std::vector<float> filtered_peak(all.size(), -INFINITY);
  std::vector<int> detected_pixels(all.size(), 0);
  for (int i = 0; i < nruns; ++i) {
    const int c = label[i];
    members[c].push_back(i);
    const PixelRun& r = runs[i];
    detected_pixels[c] += r.x1 - r.x0;
    if (psf) {
      const float* v = collect.values.data() + collect.value_begin[i];
      for (int x = 0; x < r.x1 - r.x0; ++x) filtered_peak[c] = std::max(filtered_peak[c], v[x]);
    }
  }
  result.found = static_cast<int>(all.size());
  const float saturation = static_cast<float>(image.info.saturation);
  for (std::size_t ci = 0; ci < all.size(); ++ci) {
    Component& c = all[ci];
    // Too small: rejected, unless (kPsf) its filtered peak reaches small_component_sigma.
    const bool small = detected_pixels[ci] < o.min_pixels;
    if (small && !(psf && o.small_component_sigma > 0)) {
      ++result.rejected_small;
      continue;
    }
    if (detected_pixels[ci] > o.max_pixels) {
      ++result.rejected_large;
      continue;
    }
    // The pixels measured: all (kNone) or those at >= measure_fraction of the filtered peak.
    const float cut = psf ? static_cast<float>(o.measure_fraction) * filtered_peak[ci] : 0.0f;
    for (int i : members[ci]) {
      const PixelRun& r = runs[i];
      if (!psf) {
        c.runs.push_back(r);
        continue;
      }
      // Non-finite original pixels (counted as background by the filter) are left out.
      const float* v = collect.values.data() + collect.value_begin[i];
      const float* row = image.data.data() + static_cast<std::size_t>(r.y) * w;
      auto keep = [&](int x) { return v[x - r.x0] >= cut && std::isfinite(row[x]); };
      int x = r.x0;
      while (x < r.x1) {
        while (x < r.x1 && !keep(x)) ++x;
        const int x0 = x;
        while (x < r.x1 && keep(x)) ++x;
        if (x > x0) c.runs.push_back({r.y, x0, x});
      }
    }
    c.x_min = w;
    c.y_min = h;
    c.x_max = -1;
    c.y_max = -1;
    c.peak_value = -INFINITY;
    for (const PixelRun& r : c.runs) {
      c.pixels += r.x1 - r.x0;
      c.x_min = std::min(c.x_min, r.x0);
      c.x_max = std::max(c.x_max, r.x1 - 1);
      c.y_min = std::min(c.y_min, r.y);
      c.y_max = std::max(c.y_max, r.y);
      const float* row = image.data.data() + static_cast<std::size_t>(r.y) * w;
      for (int x = r.x0; x < r.x1; ++x) {
        if (row[x] > c.peak_value) {
          c.peak_value = row[x];
          c.peak_x = x;
          c.peak_y = r.y;
        }
        if (row[x] >= saturation) c.saturated = true;
      }
    }
    if (c.runs.empty() || !std::isfinite(c.peak_value)) {  // only non-finite raw pixels
      ++result.rejected_small;
      continue;
    }
    c.background = bg.level_at(c.peak_x, c.peak_y);
    c.noise = bg.noise_at(c.peak_x, c.peak_y);
    c.pixel_noise = bg.pixel_noise.empty() ? c.noise : bg.pixel_noise_at(c.peak_x, c.peak_y);
    c.level_error = bg.level_error.empty() ? 0.0 : bg.level_error_at(c.peak_x, c.peak_y);
    const double peak = c.peak_value - c.background;
    c.detection_snr = psf ? filtered_peak[ci] / (noise_factor * c.noise) : peak / c.noise;
    if (small && !(c.detection_snr >= o.small_component_sigma)) {
      ++result.rejected_small;
      continue;
    }
    // Hot-pixel tests on the original image's 3 × 3 pixels about the peak.
    double best = -INFINITY, cross = 0;
    int ncross = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int u = c.peak_x + dx, v = c.peak_y + dy;
        if ((dx == 0 && dy == 0) || u < 0 || v < 0 || u >= w || v >= h) continue;
        const float val = image.at(u, v);
        if (!std::isfinite(val)) continue;
        best = std::max(best, val - c.background);
        if (dx == 0 || dy == 0) {
          cross += val - c.background;
          ++ncross;
        }
      }
    if (ncross > 0) cross *= 4.0 / ncross;  // at the border: scaled to four neighbours
    if ((o.min_neighbour_fraction > 0 && best < o.min_neighbour_fraction * peak) ||
        (psf && o.min_cross_fraction > 0 && cross < o.min_cross_fraction * peak)) {
      ++result.rejected_hot;
      continue;
    }
    c.touches_edge = c.x_min == 0 || c.y_min == 0 || c.x_max == w - 1 || c.y_max == h - 1;
    c.blended = is_blended(image, c, o);
    result.components.push_back(std::move(c));
  }
  return result;
}

}  // namespace startrail
