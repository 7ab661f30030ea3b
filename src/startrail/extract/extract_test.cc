// Unit tests of background, detection, centroid methods and the extractor on small
// hand-made and synthetic images with known truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/core/random.h"
#include "startrail/core/star_point.h"
#include "startrail/extract/background.h"
#include "startrail/extract/centroid.h"
#include "startrail/extract/cramer_rao.h"
#include "startrail/extract/detection.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/gaussian_fit.h"
#include "startrail/extract/streak_fit.h"
#include "startrail/extract/synthetic_test_frames.h"

namespace startrail {
namespace {

TEST(Background, RecoversLevelGradientAndNoiseDespiteStars) {
  // Sky 1000 + 0.2·x + 0.1·y ADU, Gaussian noise σ = 10, 20 bright stars.
  auto rng = make_rng(1);
  Image sky(256, 192);
  std::normal_distribution<double> n(0, 10);
  for (int y = 0; y < sky.height; ++y)
    for (int x = 0; x < sky.width; ++x)
      sky.at(x, y) = static_cast<float>(1000 + 0.2 * x + 0.1 * y + n(rng));
  for (int i = 0; i < 20; ++i)
    synthetic::add_star(sky, 5 + (i * 37) % 246, 5 + (i * 53) % 182, 1.5, 20000);
  BackgroundOptions o;
  o.tile_size = 32;
  o.sample_step = 2;
  BackgroundMap m = estimate_background(sky, o);
  EXPECT_EQ(m.tiles_x, 8);
  EXPECT_EQ(m.tiles_y, 6);
  // Inside the outer tile centres the bilinear map follows the plane (per tile the median
  // of 256 samples has σ ≈ 1.25·10/16 ≈ 0.8).
  for (int y = 16; y <= 176; y += 20)
    for (int x = 16; x <= 240; x += 28) {
      EXPECT_NEAR(m.level_at(x, y), 1000 + 0.2 * x + 0.1 * y, 3.0) << x << "," << y;
      EXPECT_NEAR(m.noise_at(x, y), 10.0, 1.5) << x << "," << y;
    }
  // Globally the gradient adds its spread: 0.2·256 px / √12 in x, 0.1·192 / √12 in y.
  EXPECT_NEAR(m.global_noise, std::sqrt(100 + std::pow(51.2, 2) / 12 + std::pow(19.2, 2) / 12),
              2.0);
  // Row interpolation equals the point interpolation.
  std::vector<float> row(256);
  m.level_row(100, row.data());
  for (int x = 0; x < 256; x += 17) EXPECT_NEAR(row[x], m.level_at(x, 100), 1e-3);
  EXPECT_THROW(estimate_background(sky, BackgroundOptions{2, 1, 3, 3, true}), Error);
}

TEST(Background, IgnoresNonFinitePixels) {
  Image img(64, 64, 100.0f);
  auto rng = make_rng(2);
  std::normal_distribution<double> n(0, 2);
  for (float& v : img.data) v += static_cast<float>(n(rng));
  for (int i = 0; i < 64; ++i) img.at(i, i) = NAN;
  BackgroundMap m = estimate_background(img, {16, 1, 3, 3, true});
  EXPECT_NEAR(m.global_level, 100, 0.3);
  EXPECT_NEAR(m.global_noise, 2, 0.2);
  EXPECT_EQ(m.invalid_pixels, 64);
}

// A flat map (level 0, noise 1) for hand-made detection tests.
BackgroundMap flat_map(int w, int h) {
  BackgroundMap m;
  m.width = w;
  m.height = h;
  m.tile_size = std::min(w, h);
  m.tiles_x = m.tiles_y = 1;
  m.level = {0.0f};
  m.noise = {1.0f};
  m.build_lookup();
  return m;
}

// Raw-image thresholding (no matched filter) at k σ, min_pixels: the hand-made shapes below.
DetectionOptions raw(double k, int min_pixels) {
  DetectionOptions o;
  o.sigma_k = k;
  o.min_pixels = min_pixels;
  o.filter = DetectionFilter::kNone;
  return o;
}

TEST(Detection, EightConnectedComponentsAndRejections) {
  Image img(20, 12);
  // Component A: a diagonal chain (only 8-connected) of 4 pixels with a peak.
  img.at(2, 2) = 20;
  img.at(3, 3) = 30;
  img.at(4, 4) = 20;
  img.at(5, 5) = 10;
  // Component B: a U shape whose arms meet only through the bottom row (tests union-find
  // merging two runs that started separately).
  for (int y = 1; y <= 4; ++y) {
    img.at(10, y) = 10;
    img.at(13, y) = 10;
  }
  for (int x = 10; x <= 13; ++x) img.at(x, 5) = 10;
  img.at(10, 1) = 12;  // peak
  // A hot pixel: bright, neighbours at the background -> rejected.
  img.at(17, 9) = 500;
  // A two-pixel event -> too small.
  img.at(2, 9) = 10;
  img.at(3, 9) = 10;
  // A NaN is never above the threshold.
  img.at(7, 10) = NAN;
  DetectionResult r = detect_components(img, flat_map(20, 12), raw(5.0, 3));
  EXPECT_EQ(r.found, 4);
  EXPECT_EQ(r.rejected_small, 2);  // hot pixel (1 px) and the pair
  ASSERT_EQ(r.components.size(), 2u);
  // Raster order of the first pixel: the U (row 1) before the chain (row 2).
  EXPECT_EQ(r.components[1].pixels, 4);
  EXPECT_EQ(r.components[1].peak_x, 3);
  EXPECT_EQ(r.components[1].peak_y, 3);
  EXPECT_EQ(r.components[0].pixels, 12);
  EXPECT_EQ(r.components[0].x_min, 10);
  EXPECT_EQ(r.components[0].x_max, 13);
  EXPECT_EQ(r.components[0].runs.size(), 9u);  // rows 1-4: two runs each; row 5: one
  EXPECT_FALSE(r.components[0].touches_edge);

  // The hot-pixel test proper: a 3-pixel event with a dominant peak whose neighbours are
  // all below 5 % of it.
  Image hot(10, 10);
  hot.at(5, 5) = 1000;
  hot.at(4, 4) = 6;
  hot.at(6, 6) = 6;
  DetectionResult h = detect_components(hot, flat_map(10, 10), raw(5.0, 3));
  EXPECT_EQ(h.found, 1);
  EXPECT_EQ(h.rejected_hot, 1);
  EXPECT_TRUE(h.components.empty());
}

TEST(Detection, EdgeSaturationAndBlendFlags) {
  Image img(64, 32);
  img.info.saturation = 1000;
  synthetic::add_star(img, 0.3, 10, 1.0, 3000);  // at the left edge
  synthetic::add_star(img, 20, 16, 1.0, 50000);  // saturated core
  synthetic::add_star(img, 40, 16, 1.2, 3000);   // a blend of two:
  synthetic::add_star(img, 45, 16, 1.2, 2000);   //   5 px apart
  for (float& v : img.data) v = std::min(v, 1000.0f);
  DetectionResult r = detect_components(img, flat_map(64, 32), raw(5.0, 3));
  ASSERT_EQ(r.components.size(), 3u);
  EXPECT_TRUE(r.components[0].touches_edge);
  EXPECT_FALSE(r.components[0].saturated);
  EXPECT_TRUE(r.components[1].saturated);
  EXPECT_FALSE(r.components[1].blended);  // a flat saturated top is one maximum
  EXPECT_TRUE(r.components[2].blended);
  EXPECT_FALSE(r.components[0].blended);
}

TEST(Detection, BlendFlagNotRaisedByNoiseOnSingleBrightStars) {
  auto rng = make_rng(3);
  int blended = 0, total = 0;
  for (int t = 0; t < 20; ++t) {
    Image img(48, 48);
    synthetic::add_star(img, 24.3, 23.7, 1.5, 50000);
    synthetic::add_noise(img, rng, 100, 5);
    BackgroundMap m = estimate_background(img, {16, 1, 3, 3, true});
    DetectionResult r = detect_components(img, m);
    for (const auto& c : r.components) {
      ++total;
      blended += c.blended;
    }
  }
  EXPECT_EQ(total, 20);
  EXPECT_EQ(blended, 0);
}

TEST(Detection, FilterNamesAndKernel) {
  for (auto f : {DetectionFilter::kNone, DetectionFilter::kPsf}) {
    auto parsed = parse_detection_filter(detection_filter_name(f));
    ASSERT_TRUE(parsed.has_value());
    EXPECT_EQ(*parsed, f);
  }
  EXPECT_FALSE(parse_detection_filter("PSF").has_value());
  EXPECT_EQ(detection_filter_names(), "none|psf");
  // σ = 1: 7 taps (±3σ), symmetric, sum 1, centre = erf(0.5/√2) / (sum of the 7).
  const std::vector<float> g = psf_filter_weights(1.0);
  ASSERT_EQ(g.size(), 7u);
  double sum = 0, sum2 = 0;
  for (float v : g) {
    sum += v;
    sum2 += static_cast<double>(v) * v;
  }
  EXPECT_NEAR(sum, 1.0, 1e-6);
  EXPECT_NEAR(g[3], std::erf(0.5 / std::sqrt(2.0)) / std::erf(3.5 / std::sqrt(2.0)), 1e-6);
  EXPECT_FLOAT_EQ(g[0], g[6]);
  EXPECT_NEAR(psf_filter_noise_factor(1.0), sum2, 1e-9);
  EXPECT_NEAR(psf_filter_noise_factor(1.0), 0.2710, 5e-4);
  EXPECT_EQ(psf_filter_weights(1.2).size(), 9u);  // r = ceil(3.6) = 4
  EXPECT_THROW(psf_filter_weights(0.0), Error);
  // The derived σ_f: the 2-D separable filter of white noise, computed directly here, has
  // σ·Σg² (measured over 256² = 65536 correlated values: within 2 %).
  auto rng = make_rng(21);
  std::normal_distribution<double> n01(0, 1);
  const int n = 262;
  std::vector<double> img(static_cast<std::size_t>(n * n));
  for (double& v : img) v = 7.0 * n01(rng);
  double s2 = 0;
  int count = 0;
  for (int y = 3; y < n - 3; ++y)
    for (int x = 3; x < n - 3; ++x) {
      double f = 0;
      for (int j = -3; j <= 3; ++j)
        for (int i = -3; i <= 3; ++i) f += g[i + 3] * g[j + 3] * img[(y + j) * n + x + i];
      s2 += f * f;
      ++count;
    }
  EXPECT_NEAR(std::sqrt(s2 / count) / (7.0 * psf_filter_noise_factor(1.0)), 1.0, 0.02);
}

TEST(Detection, MatchedFilterRejectsHotPixelsKeepsStars) {
  // 49 hot pixels per frame of 10–1000 σ on white noise: a hot pixel becomes a PSF-shaped
  // blob of several pixels in the filtered image; the original-image 3 × 3 tests reject it.
  auto rng = make_rng(31);
  const double sb = std::sqrt(125.0);
  for (double a : {10.0, 15.0, 20.0, 30.0, 100.0, 1000.0}) {
    Image img(256, 256);
    synthetic::add_noise(img, rng, 100, 5);
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 7; ++j) img.at(20 + 36 * i, 20 + 36 * j) += static_cast<float>(a * sb);
    ExtractResult r = extract_star_points(img);
    if (a >= 20) {
      EXPECT_EQ(r.points.size(), 0u) << a;
    } else {
      EXPECT_LE(r.points.size(), 5u) << a;  // measured 3–8 % leak at 10–15 σ
    }
    ExtractOptions none;
    none.detection.filter = DetectionFilter::kNone;
    EXPECT_EQ(extract_star_points(img, none).points.size(), 0u) << a;
  }
  // Stars of the same peak pixel values (σ = 1 px, peak 10–1000 σ) are all kept.
  for (double a : {10.0, 100.0, 1000.0}) {
    Image img(256, 256);
    const double flux = a * sb / std::pow(synthetic::pixel_fraction(0, 1.0), 2);
    for (int i = 0; i < 7; ++i)
      for (int j = 0; j < 7; ++j) synthetic::add_star(img, 20 + 36 * i, 20 + 36 * j, 1.0, flux);
    synthetic::add_noise(img, rng, 100, 5);
    EXPECT_EQ(extract_star_points(img).points.size(), 49u) << a;
  }
}

TEST(Centroid, MethodNamesRoundTrip) {
  for (auto m : {CentroidMethod::kCog, CentroidMethod::kIwcog, CentroidMethod::kGauss,
                 CentroidMethod::kStreak}) {
    auto parsed = parse_centroid_method(centroid_method_name(m));
    ASSERT_TRUE(parsed.has_value());
    EXPECT_EQ(*parsed, m);
    EXPECT_EQ(make_centroider(m)->method(), m);
  }
  EXPECT_FALSE(parse_centroid_method("Gauss").has_value());
  EXPECT_FALSE(parse_centroid_method("").has_value());
  EXPECT_EQ(centroid_method_names(), "cog|iwcog|gauss|streak");
}

// Noise-free stars: every method recovers the truth (CoG up to the threshold truncation,
// which is nil without noise since every non-zero pixel is above a zero threshold).
TEST(Centroid, NoiseFreeStarsExact) {
  const double cx = 15.37, cy = 16.81;
  Image img(32, 32);
  synthetic::add_star(img, cx, cy, 1.3, 10000);
  BackgroundMap m = flat_map(32, 32);
  m.noise = {1e-3f};
  DetectionResult r = detect_components(img, m, raw(5.0, 3));
  ASSERT_EQ(r.components.size(), 1u);
  const Component& c = r.components[0];
  CentroidOptions o;
  o.window_margin = 6;
  auto cog = centre_of_gravity(img, c, o);
  EXPECT_NEAR(cog.x, cx, 2e-3);
  EXPECT_NEAR(cog.y, cy, 2e-3);
  EXPECT_NEAR(cog.flux, 10000, 5);
  auto iw = weighted_centre_of_gravity(img, c, o);
  EXPECT_TRUE(iw.converged);
  EXPECT_LT(iw.iterations, o.max_iterations);
  EXPECT_NEAR(iw.x, cx, 5e-3);  // pixelation leaves a tiny bias
  EXPECT_NEAR(iw.y, cy, 5e-3);
  auto g = fit_gaussian(img, c, o);
  EXPECT_EQ(g.flags & kFlagFitFailed, 0u);
  EXPECT_NEAR(g.x, cx, 1e-4);
  EXPECT_NEAR(g.y, cy, 1e-4);
  EXPECT_NEAR(g.psf_sigma, 1.3, 1e-3);
  EXPECT_NEAR(g.flux, 10000, 1);
}

TEST(Centroid, StreakFitRecoversSegmentOfNoiseFreeStreak) {
  const double cx = 30.4, cy = 29.7, L = 12.0, angle = 0.6, sigma = 1.4;
  Image img(64, 64);
  synthetic::add_streak(img, cx, cy, L, angle, sigma, 50000, 400);
  BackgroundMap m = flat_map(64, 64);
  m.noise = {1e-2f};
  DetectionResult r = detect_components(img, m, raw(5.0, 3));
  ASSERT_EQ(r.components.size(), 1u);
  auto s = fit_streak(img, r.components[0]);
  ASSERT_TRUE(s.flags & kFlagStreak) << s.flags;
  EXPECT_NEAR(s.x, cx, 2e-3);
  EXPECT_NEAR(s.y, cy, 2e-3);
  EXPECT_NEAR(s.streak_length, L, 0.05);
  EXPECT_NEAR(s.streak_angle, angle, 2e-3);
  // Sampled model vs pixel-integrated render: σ absorbs the pixel box (σ² + 1/12).
  EXPECT_NEAR(s.psf_sigma, std::sqrt(sigma * sigma + 1.0 / 12), 0.03);
  EXPECT_NEAR(s.flux, 50000, 50000 * 0.01);
  // The closed-form model's L → 0 limit is the round Gaussian.
  EXPECT_NEAR(streak_model(1, 2, 0, 0, 1e-6, 0.3, 1.5, 1, 0),
              std::exp(-5 / (2 * 2.25)) / (2 * M_PI * 2.25), 1e-9);
}

TEST(CramerRao, NumericMatchesClosedFormForWellSampledGaussian) {
  // σ = 3 px: pixelation negligible; background-limited (flat variance).
  const double sigma = 3, flux = 5000, sb = 10;
  const int n = 40;
  PixelMeanModel model = [&](const Eigen::VectorXd& p) {
    Eigen::VectorXd mu(n * n);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        mu[y * n + x] = p[2] * pixel_gaussian_fraction(x - p[0], sigma) *
                        pixel_gaussian_fraction(y - p[1], sigma);
    return mu;
  };
  Eigen::VectorXd p(3);
  p << 19.6, 20.2, flux;
  Eigen::VectorXd var = Eigen::VectorXd::Constant(n * n, sb * sb);
  Eigen::VectorXd steps(3);
  steps << 1e-4, 1e-4, 1e-2;
  Eigen::MatrixXd crb = cramer_rao_bound(model, p, var, steps);
  const double closed = std::sqrt(8 * M_PI * std::pow(sigma, 4) * sb * sb / (flux * flux));
  EXPECT_NEAR(std::sqrt(crb(0, 0)) / closed, 1.0, 0.02);
  // Photon-limited: variance = μ (plus a tiny floor) gives σ²/N.
  Eigen::VectorXd var2 = model(p).array() + 1e-9;
  Eigen::MatrixXd crb2 = cramer_rao_bound(model, p, var2, steps);
  EXPECT_NEAR(std::sqrt(crb2(1, 1)) / std::sqrt((sigma * sigma + 1.0 / 12) / flux), 1.0, 0.03);
  EXPECT_NEAR(crb_gaussian_approx(flux, sigma, sb) / std::hypot(closed, sigma / std::sqrt(flux)),
              1.0, 1e-12);
}

// Noise correlated between pixels (here white noise bilinearly upsampled ×2, as a resized or
// demosaiced frame has) passes the matched filter with a larger σ_f than the kernel-derived
// one: the measured σ_f raises the threshold, so noise peaks are not taken for stars, while a
// white-noise frame keeps its threshold exactly.
TEST(Detection, CorrelatedNoiseRaisesTheThresholdWhiteNoiseKeepsIt) {
  auto rng = make_rng(31);
  std::normal_distribution<double> n(0, 10);
  Image white(512, 512);
  for (float& v : white.data) v = static_cast<float>(500 + n(rng));
  const BackgroundMap bw = estimate_background(white);
  const DetectionResult dw = detect_components(white, bw);
  EXPECT_EQ(dw.correlated_noise_ratio, 1.0);
  EXPECT_LE(dw.components.size(), 1u);

  Image coarse(256, 256);
  for (float& v : coarse.data) v = static_cast<float>(n(rng));
  Image up(512, 512);
  for (int y = 0; y < 512; ++y)
    for (int x = 0; x < 512; ++x) {
      const double u = std::clamp((x - 0.5) / 2, 0.0, 255.0),
                   v = std::clamp((y - 0.5) / 2, 0.0, 255.0);
      const int x0 = std::min(254, static_cast<int>(u)), y0 = std::min(254, static_cast<int>(v));
      const double fx = u - x0, fy = v - y0;
      up.at(x, y) = static_cast<float>(
          500 + (1 - fy) * ((1 - fx) * coarse.at(x0, y0) + fx * coarse.at(x0 + 1, y0)) +
          fy * ((1 - fx) * coarse.at(x0, y0 + 1) + fx * coarse.at(x0 + 1, y0 + 1)));
    }
  std::vector<Eigen::Vector2d> stars;
  for (int i = 0; i < 10; ++i) {
    stars.emplace_back(40 + 45.3 * i, 60 + 41.7 * ((i * 7) % 10));
    synthetic::add_star(up, stars.back().x(), stars.back().y(), 2.0, 20000);
  }
  const BackgroundMap bu = estimate_background(up);
  auto count = [&](const DetectionResult& d, int& found, int& spurious) {
    found = spurious = 0;
    for (const Component& c : d.components) {
      bool star = false;
      for (const auto& s : stars) star |= std::hypot(c.peak_x - s.x(), c.peak_y - s.y()) < 4;
      found += star;
      spurious += !star;
    }
  };
  int found = 0, spurious = 0;
  DetectionOptions derived;
  derived.measure_filtered_noise = false;
  count(detect_components(up, bu, derived), found, spurious);
  EXPECT_EQ(found, 10);
  EXPECT_GT(spurious, 20);  // the kernel-derived σ_f: noise peaks by the dozen
  const DetectionResult du = detect_components(up, bu);
  count(du, found, spurious);
  std::printf("correlated noise: measured / derived σ_f %.2f; noise peaks %d\n",
              du.correlated_noise_ratio, spurious);
  EXPECT_GT(du.correlated_noise_ratio, 1.5);
  EXPECT_EQ(found, 10);
  EXPECT_LE(spurious, 2);
}

// 8-bit frames with the sRGB tone curve on a dark sky (the sky at 25 of 255 in linear units
// with σ 13, clipped at 0, as LOST's frames): the pixel noise is skewed, with a long tail
// below the level, so the filtered noise's median sits below the level and its two-sided σ
// is wide. The threshold the σ_f measure sets is at most k σ above that median: the MAD
// ratio alone (1.22–1.31 here) raised it by 20–30 % and kept 27 of the 143 stars (linear
// peak SNR 4.25–5.25) that the kernel-derived threshold finds (now 102), with no more noise
// peaks than that.
double srgb_encode(double linear) {
  const double x = std::clamp(linear, 0.0, 1.0);
  return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1 / 2.4) - 0.055;
}

TEST(Detection, ToneCurvedEightBitSkyKeepsTheStarsOfTheDerivedThreshold) {
  int found_derived = 0, spurious_derived = 0, found = 0, spurious = 0;
  for (std::uint64_t seed = 47; seed < 50; ++seed) {
    auto rng = make_rng(seed);
    std::normal_distribution<double> sky(25, 13);
    Image linear(512, 512);
    for (float& v : linear.data) v = static_cast<float>(sky(rng));
    std::vector<Eigen::Vector2d> stars;
    const double peak_fraction = std::pow(synthetic::pixel_fraction(0, 1.0), 2);
    for (int i = 0; i < 64; ++i) {  // 8 × 8 stars 63 px apart, peak 4.25–5.25 σ (linear)
      stars.emplace_back(30 + 63.1 * (i % 8) + 0.37 * i, 30 + 63.3 * (i / 8) + 0.21 * i);
      const double peak = 13 * (4.25 + (i % 5) * 0.25);
      synthetic::add_star(linear, stars.back().x(), stars.back().y(), 1.0, peak / peak_fraction);
    }
    Image frame(512, 512);
    for (std::size_t i = 0; i < frame.data.size(); ++i)
      frame.data[i] = static_cast<float>(
          std::clamp(std::round(255 * srgb_encode(linear.data[i] / 255.0)), 0.0, 255.0));
    frame.info.saturation = 255;
    const BackgroundMap bg = estimate_background(frame);
    auto count = [&](const DetectionResult& d, int& stars_found, int& noise_peaks) {
      for (const Component& c : d.components) {
        bool star = false;
        for (const auto& s : stars) star |= std::hypot(c.peak_x - s.x(), c.peak_y - s.y()) < 3;
        stars_found += star;
        noise_peaks += !star;
      }
    };
    DetectionOptions derived;
    derived.measure_filtered_noise = false;
    count(detect_components(frame, bg, derived), found_derived, spurious_derived);
    const DetectionResult d = detect_components(frame, bg);
    count(d, found, spurious);
    std::printf("sRGB 8-bit sky, seed %d: measured / derived σ_f %.3f\n", static_cast<int>(seed),
                d.correlated_noise_ratio);
  }
  std::printf("sRGB 8-bit sky: stars %d (derived threshold %d) of 192, noise peaks %d (%d)\n",
              found, found_derived, spurious, spurious_derived);
  EXPECT_GE(found_derived, 120);  // stars near the threshold, not only bright ones
  EXPECT_LE(spurious_derived, 1);
  EXPECT_GE(found, 0.6 * found_derived);
  EXPECT_LE(spurious, 1);
}

// A lit, textured foreground (buildings, trees) under the sky: its points are flagged
// kFlagRoughBackground (the identifier sorts them last), the stars on the sky are not.
TEST(Extractor, PointsOnARoughForegroundAreFlaggedStarsAreNot) {
  Image img(320, 256);
  const int skyline = 180;
  std::vector<Eigen::Vector2d> stars;
  for (int i = 0; i < 8; ++i) {
    stars.emplace_back(20 + 37.1 * i, 15 + 16.1 * ((i * 5) % 8));
    synthetic::add_star(img, stars.back().x(), stars.back().y(), 1.2, 6000);
  }
  for (int y = skyline; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      img.at(x, y) += static_cast<float>(400 + 300 * std::sin(x / 5.0) * std::cos(y / 4.0));
  for (int i = 0; i < 10; ++i)  // lamps, brighter than every star
    synthetic::add_star(img, 15 + 31.3 * i, skyline + 10 + 7 * (i % 9), 1.5, 60000);
  auto rng = make_rng(32);
  synthetic::add_noise(img, rng, 200, 5);
  ExtractResult r = extract_star_points(img);
  int stars_found = 0, flagged_sky = 0, foreground = 0, flagged_foreground = 0;
  for (const StarPoint& p : r.points) {
    const bool rough = (p.flags & kFlagRoughBackground) != 0;
    if (p.y < skyline - 40) {
      flagged_sky += rough;
      for (const auto& s : stars) stars_found += std::hypot(p.x - s.x(), p.y - s.y()) < 1;
    } else if (p.y > skyline + 8) {
      ++foreground;
      flagged_foreground += rough;
    }
  }
  EXPECT_EQ(stars_found, 8);
  EXPECT_EQ(flagged_sky, 0);
  EXPECT_GE(foreground, 10);
  EXPECT_EQ(flagged_foreground, foreground);
  EXPECT_GE(r.diagnostics.rough_background, flagged_foreground);
  ExtractOptions off;
  off.rough_background_factor = 0;
  for (const StarPoint& p : extract_star_points(img, off).points)
    EXPECT_EQ(p.flags & kFlagRoughBackground, 0u);
}

TEST(Extractor, EmptySaturatedAndNaNImages) {
  ExtractResult e = extract_star_points(Image{});
  EXPECT_TRUE(e.points.empty());
  EXPECT_TRUE(e.diagnostics.empty_image);

  Image sat(64, 64, 65535.0f);
  ExtractResult s = extract_star_points(sat);
  EXPECT_TRUE(s.points.empty());
  EXPECT_DOUBLE_EQ(s.diagnostics.saturated_fraction, 1.0);

  Image img(96, 96);
  synthetic::add_star(img, 30.2, 40.6, 1.2, 20000);
  synthetic::add_star(img, 70.8, 20.1, 1.2, 20000);
  auto rng = make_rng(4);
  synthetic::add_noise(img, rng, 200, 5);
  for (int y = 55; y < 60; ++y)  // dead rows (5, so the background samples some)
    for (int x = 0; x < 96; ++x) img.at(x, y) = NAN;
  img.at(31, 40) = NAN;  // and a dead pixel in a star
  ExtractOptions o;
  o.background.tile_size = 32;
  for (auto method : {CentroidMethod::kCog, CentroidMethod::kIwcog, CentroidMethod::kGauss}) {
    o.method = method;
    ExtractResult r = extract_star_points(img, o);
    ASSERT_EQ(r.points.size(), 2u) << centroid_method_name(method);
    EXPECT_GT(r.diagnostics.invalid_pixels, 0);
    EXPECT_NEAR(r.diagnostics.background, 200, 2);
    EXPECT_NEAR(r.diagnostics.noise, std::sqrt(225.0), 1.5);
    EXPECT_NEAR(r.points[0].x, 70.8, 0.1);
    // The dead pixel beside the peak pulls the moment methods off; the fit is immune.
    EXPECT_NEAR(r.points[1].x, 30.2, method == CentroidMethod::kGauss ? 0.1 : 0.6);
    for (const auto& p : r.points) {
      EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.sigma_xy));
      EXPECT_GT(p.sigma_xy, 0);
    }
  }
}

}  // namespace
}  // namespace startrail
