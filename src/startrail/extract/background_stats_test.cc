// robust_stats (radix sort, binary-search MAD) against a direct implementation of the
// documented statistics (selection by std::nth_element on every clipping pass): the same
// median, σ and sample count, bit for bit, on samples with many ties (integers), fractional
// and negative values, outliers, both parities of n and sizes around the sort's cut-over.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/core/random.h"
#include "startrail/extract/background.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/synthetic_test_frames.h"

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

// Integer frames whose noise is below 1 ADU, with 16 stars of 40 ADU (peak ≈ 6 ADU) per
// 512² frame: false detections and stars found, with the given background options.
struct SubAduCounts {
  int stars = 0, found = 0, spurious = 0;
};
SubAduCounts count_sub_adu(double level, double sigma, const BackgroundOptions& bo,
                           std::vector<float>* levels = nullptr, int frames = 4) {
  auto rng = make_rng(21);
  std::normal_distribution<double> noise(0, sigma);
  SubAduCounts c;
  for (int frame = 0; frame < frames; ++frame) {
    Image img(512, 512, 0.0f);
    std::vector<std::pair<double, double>> truth;
    for (int i = 0; i < 16; ++i) {
      const double x = 40 + 140 * (i % 4) + 0.37 * frame, y = 40 + 140 * (i / 4) + 0.21 * i;
      synthetic::add_star(img, x, y, 1.0, 40.0);
      truth.emplace_back(x, y);
    }
    for (float& v : img.data) v = static_cast<float>(std::round(level + v + noise(rng)));
    c.stars += static_cast<int>(truth.size());
    ExtractOptions o;
    o.background = bo;
    for (const StarPoint& p : extract_star_points(img, o).points) {
      bool near = false;
      for (const auto& [x, y] : truth) near = near || std::hypot(p.x - x, p.y - y) < 1.5;
      (near ? c.found : c.spurious) += 1;
    }
    if (levels && frame == 0) *levels = estimate_background(img, bo).level;
  }
  return c;
}

TEST(Background, SubAduIntegerFramesLevelIsTheMeanPixelValue) {
  // 100.4 ± 0.2 rounded: 69 % of the sky is 100, 31 % is 101, a mean of 100.31. The median
  // (100) would sit 0.56σ below it, ~2σ_f after the matched filter.
  std::vector<float> levels;
  const SubAduCounts c = count_sub_adu(100.4, 0.2, BackgroundOptions{}, &levels);
  for (float l : levels) EXPECT_NEAR(l, 100.31, 0.05);
  EXPECT_EQ(c.found, c.stars);
  EXPECT_EQ(c.spurious, 0);
}

TEST(Background, SubAduIntegerFramesNoiseFloorStopsChanceClusters) {
  // Levels just below an integer with σ = 0.28–0.33 ADU, rounded: 90 %+ of the sky one value.
  // The measured σ is then ~0.3 ADU, or 0 when clipping leaves one value, and the 5σ_f
  // threshold for Gaussian noise is crossed by chance clusters of +1 values, or by every
  // star's wing; with σ floored at ½ ADU none is, and every star is found.
  BackgroundOptions off;
  off.quantized_noise_floor = 0;
  int spurious_without = 0;
  for (double level : {100.85, 100.9, 100.95})
    for (double sigma : {0.28, 0.3, 0.33}) {
      spurious_without += count_sub_adu(level, sigma, off).spurious;
      const SubAduCounts with = count_sub_adu(level, sigma, BackgroundOptions{});
      EXPECT_EQ(with.spurious, 0) << level << " ± " << sigma;
      EXPECT_EQ(with.found, with.stars) << level << " ± " << sigma;
    }
  EXPECT_GT(spurious_without, 8) << "the case the floor is for no longer arises";
}

TEST(Background, QuantizedNoiseFloorOnlyForIntegerFramesAndChecked) {
  auto rng = make_rng(22);
  std::normal_distribution<double> noise(0, 0.1);
  Image img(256, 256, 0.0f);
  for (float& v : img.data) v = static_cast<float>(100.2 + noise(rng));  // not integers
  const BackgroundMap m = estimate_background(img, BackgroundOptions{});
  EXPECT_NEAR(m.global_noise, 0.1, 0.02);
  for (float& v : img.data) v = std::round(v);  // almost all 100
  const BackgroundMap q = estimate_background(img, BackgroundOptions{});
  EXPECT_EQ(q.global_noise, 0.5);
  for (float s : q.noise) EXPECT_EQ(s, 0.5f);
  // The centroid errors keep the measured σ, but not below the rounding of a star's pixels.
  for (float s : q.pixel_noise) EXPECT_FLOAT_EQ(s, static_cast<float>(std::sqrt(1.0 / 12.0)));
  BackgroundOptions bad;
  bad.quantized_noise_floor = -1;
  EXPECT_THROW(estimate_background(img, bad), Error);
  bad.quantized_noise_floor = NAN;
  EXPECT_THROW(estimate_background(img, bad), Error);
}

}  // namespace
}  // namespace startrail
