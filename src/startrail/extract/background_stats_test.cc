// robust_stats (radix sort, binary-search MAD) against a direct implementation of the
// documented statistics (selection by std::nth_element on every clipping pass): the same
// median, σ and sample count, bit for bit, on samples with many ties (integers), fractional
// and negative values, outliers, both parities of n and sizes around the sort's cut-over.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "startrail/core/random.h"
#include "startrail/extract/background.h"

namespace startrail {
namespace {

// Median of v (reordered) as a float: the middle value, or the mean of the two middle ones.
float direct_median(std::vector<float> v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const float m = v[mid];
  if (v.size() % 2 == 1) return m;
  const float lower = *std::max_element(v.begin(), v.begin() + mid);
  return 0.5f * (m + lower);
}

RobustStats direct_stats(std::vector<float> v, double clip_sigma, int iterations) {
  RobustStats s;
  if (v.empty()) return s;
  double med = 0, sigma = 0, prev_med = 0;
  for (int it = 0; it <= iterations; ++it) {
    med = direct_median(v);
    std::vector<float> dev(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) dev[i] = std::fabs(v[i] - static_cast<float>(med));
    sigma = 1.4826 * direct_median(dev);
    if (sigma <= 0) {
      double sum2 = 0;
      for (float x : v) sum2 += (x - med) * (x - med);
      sigma = std::sqrt(sum2 / static_cast<double>(v.size()));
    }
    if (it == iterations || sigma <= 0) break;
    if (it > 0 && std::abs(med - prev_med) < 0.01 * sigma) break;
    prev_med = med;
    const float lo = static_cast<float>(med - clip_sigma * sigma);
    const float hi = static_cast<float>(med + clip_sigma * sigma);
    std::vector<float> kept;
    for (float x : v)
      if (x >= lo && x <= hi) kept.push_back(x);
    if (kept.size() == v.size() || kept.size() < 3) break;
    v = kept;
  }
  s.median = med;
  s.sigma = sigma;
  s.used = v.size();
  return s;
}

TEST(BackgroundStats, RobustStatsEqualsDirectSelection) {
  auto rng = make_rng(77);
  std::normal_distribution<double> noise(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const std::size_t sizes[] = {1, 2, 3, 4, 7, 31, 32, 33, 64, 169, 170, 1000, 8192};
  int cases = 0;
  for (std::size_t n : sizes)
    for (int kind = 0; kind < 5; ++kind)
      for (int rep = 0; rep < 8; ++rep) {
        std::vector<float> v(n);
        for (float& x : v) {
          double value = 0;
          switch (kind) {
            case 0:  // 16-bit-like sky: integers, many ties
              value = std::round(120 + 11 * noise(rng));
              break;
            case 1:  // fractional (calibrated) data
              value = 120 + 11 * noise(rng);
              break;
            case 2:  // around zero: negative and positive values
              value = 3 * noise(rng);
              break;
            case 3:  // integers with bright outliers (stars): wide key range
              value = std::round(u(rng) < 0.1 ? 200 + 60000 * u(rng) : 100 + 5 * noise(rng));
              break;
            default:  // coarsely quantised: few distinct values (MAD 0 fallback)
              value = std::round(u(rng) * 2.2);
              break;
          }
          x = static_cast<float>(value);
        }
        const RobustStats want = direct_stats(v, 3.0, 3);
        std::vector<float> work = v;
        const RobustStats got = robust_stats(work, 3.0, 3);
        ASSERT_EQ(got.median, want.median) << "n " << n << " kind " << kind << " rep " << rep;
        ASSERT_EQ(got.sigma, want.sigma) << "n " << n << " kind " << kind << " rep " << rep;
        ASSERT_EQ(got.used, want.used) << "n " << n << " kind " << kind << " rep " << rep;
        // The clipped samples come first, sorted.
        ASSERT_TRUE(std::is_sorted(work.begin(), work.begin() + static_cast<long>(got.used)));
        ++cases;
      }
  EXPECT_EQ(cases, 13 * 5 * 8);
}

TEST(BackgroundStats, MedianFilterOfTileGridRemovesOneBrightTile) {
  // A flat 8 × 8 tile grid (level 100, noise 5 at 64 px tiles) with one tile raised by a
  // bright star: the 3 × 3 median filter must restore the level there and leave the rest.
  Image img(512, 512, 100.0f);
  auto rng = make_rng(3);
  std::normal_distribution<double> noise(0, 5);
  for (float& v : img.data) v = static_cast<float>(std::round(100 + noise(rng)));
  for (int y = 192; y < 256; ++y)
    for (int x = 256; x < 320; ++x) img.at(x, y) += 5000.0f;  // tile (4, 3) all bright
  BackgroundOptions o;
  const BackgroundMap m = estimate_background(img, o);
  ASSERT_EQ(m.tiles_x, 8);
  ASSERT_EQ(m.tiles_y, 8);
  for (std::size_t i = 0; i < m.level.size(); ++i) {
    EXPECT_NEAR(m.level[i], 100.0, 1.5) << "tile " << i;
    EXPECT_NEAR(m.noise[i], 5.0, 1.0) << "tile " << i;
  }
  o.median_filter = false;
  const BackgroundMap raw = estimate_background(img, o);
  EXPECT_GT(raw.level[3 * 8 + 4], 4000.0);  // without the filter the tile keeps the star
}

TEST(BackgroundStats, SampleScreeningCountsAndIntegerTest) {
  // 256 × 256, 64 px tiles, every 5th pixel from 2: 13 × 13 samples per tile, 2704 in all.
  auto rng = make_rng(11);
  std::normal_distribution<double> noise(0, 5);
  Image img(256, 256, 0.0f);
  for (float& v : img.data) v = static_cast<float>(std::round(1000 + noise(rng)));
  img.info.saturation = 1010;  // some samples at or above it
  long long at_saturation = 0;
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x)
      if (y % 64 % 5 == 2 && x % 64 % 5 == 2)  // each tile samples from 2, every 5th
        at_saturation += img.at(x, y) >= 1010.0f;
  const BackgroundOptions o;
  const BackgroundMap m = estimate_background(img, o);
  EXPECT_EQ(m.samples, 2704);
  EXPECT_EQ(m.saturated_samples, at_saturation);
  EXPECT_EQ(m.invalid_pixels, 0);
  // Integer data: the level's error includes the median's rounding, 1/12 ADU². A value of
  // 2.5e7 is an integer as a float either way; shifting the others by 0.25 makes the data
  // fractional and leaves every statistic but that term unchanged.
  Image whole = img;
  whole.at(2, 2) = 2.5e7f;
  Image frac = whole;
  for (float& v : frac.data)
    if (v < 1e7f) v += 0.25f;
  const BackgroundMap mw = estimate_background(whole, o);
  const BackgroundMap mf = estimate_background(frac, o);
  for (std::size_t i = 0; i < m.level_error.size(); ++i)
    EXPECT_NEAR(mw.level_error[i] * mw.level_error[i] - mf.level_error[i] * mf.level_error[i],
                1.0 / 12.0, 1e-4)
        << "tile " << i;
  // Non-finite samples are counted and left out, in tile (0, 0) and the global statistics.
  Image bad = img;
  bad.at(2, 2) = NAN;
  bad.at(7, 2) = INFINITY;
  bad.at(12, 2) = -INFINITY;
  const BackgroundMap mb = estimate_background(bad, o);
  EXPECT_EQ(mb.invalid_pixels, 3);
  EXPECT_EQ(mb.samples, 2704);
  EXPECT_TRUE(std::isfinite(mb.global_level));
  EXPECT_NEAR(mb.level[0], m.level[0], 1.0);
  EXPECT_NEAR(mb.global_level, m.global_level, 0.5);
}

}  // namespace
}  // namespace startrail
