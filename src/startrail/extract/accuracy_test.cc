// Centroid accuracy against truth and against the Cramér–Rao bound (CRB) of the same
// simulated conditions, and detection completeness / false detections vs SNR.
//
// Conditions: pixel-integrated Gaussian PSF σ = 1.2 px; sky 100 e⁻/px, read noise 5 e⁻,
// gain 1 (ADU = e⁻), Gaussian noise of variance read² + sky + signal (synthetic_test_frames.h).
// CRB: F = Σ_pixels (∂μ/∂θ)(∂μ/∂θ)ᵀ / var_pixel over the frame, θ = all parameters of the
// rendered model (position, σ, flux, sky; for streaks also length and angle), numerically
// differentiated renders (cramer_rao.h); the reported bound is √(mean over trials of F⁻¹_xx).
// The tables are printed so the numbers in the report can be reproduced:
//   build/src/startrail/test_extract --gtest_filter='Accuracy*'
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "startrail/core/random.h"
#include "startrail/extract/cramer_rao.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/synthetic_test_frames.h"

namespace startrail {
namespace {

constexpr double kSigma = 1.2, kSky = 100, kRead = 5;

struct Errors {
  double sum2 = 0, sum_along = 0, sum2_along = 0, sum2_across = 0, sum_sigma2 = 0;
  int n = 0, missed = 0;
  double rms() const { return std::sqrt(sum2 / (2.0 * n)); }  // per axis
  double rms_along() const { return std::sqrt(sum2_along / n); }
  double rms_across() const { return std::sqrt(sum2_across / n); }
  double bias_along() const { return sum_along / n; }
  double reported() const { return std::sqrt(sum_sigma2 / n); }  // RMS of sigma_xy
};

ExtractOptions options_for(CentroidMethod m) {
  ExtractOptions o;
  o.background.tile_size = 16;
  o.background.sample_step = 1;
  o.method = m;
  o.centroid.gain = 1.0;
  return o;
}

// The brightest point within 3 px + L/2 of the truth; false if none.
bool nearest(const ExtractResult& r, double x, double y, double reach, StarPoint& out) {
  double best = -1;
  for (const auto& p : r.points)
    if (std::hypot(p.x - x, p.y - y) < reach && p.flux > best) {
      best = p.flux;
      out = p;
    }
  return best >= 0;
}

Eigen::VectorXd frame_variance(const Eigen::VectorXd& mu) {
  return (mu.array() + kRead * kRead).matrix();  // mu includes the sky
}

TEST(Accuracy, StaticStarsAgainstCramerRao) {
  const int n = 31, trials = 300;
  std::printf("static stars, σ=%.1f px, sky %.0f e-, read %.0f e-\n", kSigma, kSky, kRead);
  std::printf("%8s %8s | %9s %9s %9s %9s | ratio to CRB\n", "flux", "peakSNR", "CRB", "cog",
              "iwcog", "gauss");
  for (double flux : {2000.0, 10000.0, 50000.0}) {
    const CentroidMethod methods[3] = {CentroidMethod::kCog, CentroidMethod::kIwcog,
                                       CentroidMethod::kGauss};
    Errors err[3];
    double crb_var = 0;
    auto rng = make_rng(42, static_cast<std::uint64_t>(flux));
    std::uniform_real_distribution<double> phase(-0.5, 0.5);
    for (int t = 0; t < trials; ++t) {
      const double cx = 15 + phase(rng), cy = 15 + phase(rng);
      Image img(n, n);
      synthetic::add_star(img, cx, cy, kSigma, flux);
      synthetic::add_noise(img, rng, kSky, kRead);
      for (int m = 0; m < 3; ++m) {
        ExtractResult r = extract_star_points(img, options_for(methods[m]));
        StarPoint p;
        if (!nearest(r, cx, cy, 3, p)) {
          ++err[m].missed;
          continue;
        }
        err[m].sum2 += (p.x - cx) * (p.x - cx) + (p.y - cy) * (p.y - cy);
        err[m].sum_sigma2 += p.sigma_xy * p.sigma_xy;
        ++err[m].n;
      }
      if (t % 10 == 0) {  // the bound varies little with the sub-pixel phase: sample it
        PixelMeanModel model = [&](const Eigen::VectorXd& q) {
          Image s(n, n);
          synthetic::add_star(s, q[0], q[1], q[2], q[3]);
          Eigen::VectorXd mu(n * n);
          for (int i = 0; i < n * n; ++i) mu[i] = s.data[i] + q[4];
          return mu;
        };
        Eigen::VectorXd q(5), steps(5);
        q << cx, cy, kSigma, flux, kSky;
        steps << 1e-3, 1e-3, 1e-3, 1e-2 * std::sqrt(flux), 1e-2;
        Eigen::MatrixXd crb = cramer_rao_bound(model, q, frame_variance(model(q)), steps);
        crb_var += 0.5 * (crb(0, 0) + crb(1, 1)) / (trials / 10);
      }
    }
    const double crb = std::sqrt(crb_var);
    const double peak_snr = flux / (2 * M_PI * kSigma * kSigma) / std::sqrt(kSky + kRead * kRead);
    std::printf("%8.0f %8.1f | %9.5f %9.5f %9.5f %9.5f | %5.2f %5.2f %5.2f\n", flux, peak_snr, crb,
                err[0].rms(), err[1].rms(), err[2].rms(), err[0].rms() / crb, err[1].rms() / crb,
                err[2].rms() / crb);
    std::printf("%8s %8s | reported sigma_xy / measured RMS: %5.2f %5.2f %5.2f\n", "", "",
                err[0].reported() / err[0].rms(), err[1].reported() / err[1].rms(),
                err[2].reported() / err[2].rms());
    for (int m = 0; m < 3; ++m) {
      EXPECT_EQ(err[m].missed, 0) << flux;
      // The reported uncertainty (error propagation / fit covariance) is calibrated for the
      // windowed methods; the CoG's propagation misses the threshold truncation error, so it
      // is only a lower limit (measured 0.44–0.78 of the RMS).
      if (m > 0) {
        EXPECT_GT(err[m].reported(), 0.7 * err[m].rms()) << m << " " << flux;
        EXPECT_LT(err[m].reported(), 1.4 * err[m].rms()) << m << " " << flux;
      } else {
        EXPECT_LT(err[m].reported(), 1.1 * err[m].rms()) << flux;
      }
      // No estimator beats the bound (beyond the sampling error of the RMS: ~4 % at 300).
      EXPECT_GT(err[m].rms(), 0.85 * crb) << m << " " << flux;
    }
    // The Gaussian fit (photon-noise weights) is efficient at every SNR tested.
    EXPECT_LT(err[2].rms(), 1.5 * crb) << flux;
    if (flux >= 50000) {  // high SNR: the moment methods too
      EXPECT_LT(err[0].rms(), 1.5 * crb);
      EXPECT_LT(err[1].rms(), 1.5 * crb);
    }
  }
}

TEST(Accuracy, SmearedStarsAgainstCramerRao) {
  const int n = 64, trials = 150;
  const double flux = 50000;
  std::printf("smeared stars, flux %.0f e-, σ=%.1f px: RMS per axis, along/across the streak\n",
              flux, kSigma);
  std::printf("%6s | %8s %8s | %8s %8s %8s | %8s %8s %8s | %8s\n", "L(px)", "CRBalong", "CRBacr",
              "streakAl", "streakAc", "biasAl", "cogAl", "cogAc", "biasAl", "gaussAl");
  for (double L : {5.0, 10.0, 20.0}) {
    const CentroidMethod methods[3] = {CentroidMethod::kStreak, CentroidMethod::kCog,
                                       CentroidMethod::kGauss};
    Errors err[3];
    auto rng = make_rng(7, static_cast<std::uint64_t>(L));
    std::uniform_real_distribution<double> phase(-0.5, 0.5), turn(0, M_PI);
    double crb_along = 0, crb_across = 0;
    for (int t = 0; t < trials; ++t) {
      const double cx = 32 + phase(rng), cy = 32 + phase(rng), th = turn(rng);
      Image img(n, n);
      synthetic::add_streak(img, cx, cy, L, th, kSigma, flux);
      synthetic::add_noise(img, rng, kSky, kRead);
      const Eigen::Vector2d u(std::cos(th), std::sin(th)), v(-std::sin(th), std::cos(th));
      for (int m = 0; m < 3; ++m) {
        ExtractOptions o = options_for(methods[m]);
        ExtractResult r = extract_star_points(img, o);
        StarPoint p;
        if (!nearest(r, cx, cy, 3 + L / 2, p)) {
          ++err[m].missed;
          continue;
        }
        const Eigen::Vector2d e(p.x - cx, p.y - cy);
        err[m].sum2 += e.squaredNorm();
        err[m].sum_along += e.dot(u);
        err[m].sum2_along += e.dot(u) * e.dot(u);
        err[m].sum2_across += e.dot(v) * e.dot(v);
        ++err[m].n;
        if (methods[m] == CentroidMethod::kStreak) {
          EXPECT_TRUE(p.flags & kFlagStreak);
          EXPECT_NEAR(p.streak_length, L, 0.1 * L + 0.5);
          const double dth = std::remainder(p.streak_angle - th, M_PI);
          EXPECT_LT(std::abs(dth), 0.05 + 2.0 / L) << L << " " << th;
        }
      }
      if (t % 30 == 0) {  // bound sampled at a few angles and phases
        PixelMeanModel model = [&](const Eigen::VectorXd& q) {
          Image s(n, n);
          synthetic::add_streak(s, q[0], q[1], q[2], q[3], q[4], q[5], 200);
          Eigen::VectorXd mu(n * n);
          for (int i = 0; i < n * n; ++i) mu[i] = s.data[i] + q[6];
          return mu;
        };
        Eigen::VectorXd q(7), steps(7);
        q << cx, cy, L, th, kSigma, flux, kSky;
        steps << 1e-3, 1e-3, 1e-3, 1e-4, 1e-3, 1.0, 1e-2;
        Eigen::MatrixXd crb = cramer_rao_bound(model, q, frame_variance(model(q)), steps);
        const Eigen::Matrix2d c = crb.topLeftCorner<2, 2>();
        crb_along += u.dot(c * u) / (trials / 30);
        crb_across += v.dot(c * v) / (trials / 30);
      }
    }
    const double ca = std::sqrt(crb_along), cc = std::sqrt(crb_across);
    std::printf("%6.1f | %8.5f %8.5f | %8.5f %8.5f %8.5f | %8.5f %8.5f %8.5f | %8.5f\n", L, ca, cc,
                err[0].rms_along(), err[0].rms_across(), err[0].bias_along(), err[1].rms_along(),
                err[1].rms_across(), err[1].bias_along(), err[2].rms_along());
    for (int m = 0; m < 3; ++m) {
      ASSERT_EQ(err[m].missed, 0) << L;
      // Unbiased along the streak: mean error within 3 standard errors.
      EXPECT_LT(std::abs(err[m].bias_along()), 3 * err[m].rms_along() / std::sqrt(trials) + 1e-3)
          << m << " " << L;
    }
    // The streak fit is efficient; the CoG of a symmetric streak is fine too.
    EXPECT_LT(err[0].rms_along(), 1.5 * ca) << L;
    EXPECT_LT(err[0].rms_across(), 1.5 * cc) << L;
    EXPECT_LT(err[1].rms_along(), 2.5 * ca) << L;
    EXPECT_LT(err[1].rms_across(), 2.5 * cc) << L;
  }
}

// Completeness vs peak SNR for the raw-image threshold (kNone) and the matched filter (kPsf,
// kernel σ 1 px on σ = 1.2 px stars), k = 5 each. Measured (4 frames × 49 stars):
//   peak SNR      3      4      5      7     10
//   none      0.000  0.000  0.041  0.699  1.000
//   psf       0.663  0.995  1.000  1.000  1.000
TEST(Accuracy, CompletenessAndFalseDetectionsVsSnr) {
  const int n = 256, per_side = 7, frames = 4;
  const double sb = std::sqrt(kSky + kRead * kRead);
  const double snrs[] = {3.0, 4.0, 5.0, 7.0, 10.0};
  double comp[2][5] = {};
  for (int fi = 0; fi < 2; ++fi) {
    const DetectionFilter filter = fi == 0 ? DetectionFilter::kNone : DetectionFilter::kPsf;
    std::printf("detection (filter %s, k=5, min 3 px): peak SNR = F/(2πσ²)/σ_sky\n%8s %12s %10s\n",
                std::string(detection_filter_name(filter)).c_str(), "peakSNR", "completeness",
                "false/frm");
    for (int si = 0; si < 5; ++si) {
      const double snr = snrs[si];
      const double flux = snr * sb * 2 * M_PI * kSigma * kSigma;
      auto rng = make_rng(11, static_cast<std::uint64_t>(snr * 10));
      std::uniform_real_distribution<double> phase(-0.5, 0.5);
      int found = 0, total = 0, spurious = 0;
      for (int f = 0; f < frames; ++f) {
        Image img(n, n);
        std::vector<Eigen::Vector2d> truth;
        for (int i = 0; i < per_side; ++i)
          for (int j = 0; j < per_side; ++j) {
            Eigen::Vector2d c(20 + 36 * i + phase(rng), 20 + 36 * j + phase(rng));
            synthetic::add_star(img, c.x(), c.y(), kSigma, flux);
            truth.push_back(c);
          }
        synthetic::add_noise(img, rng, kSky, kRead);
        ExtractOptions o;
        o.detection.filter = filter;
        ExtractResult r = extract_star_points(img, o);
        std::vector<char> used(r.points.size(), 0);
        for (const auto& c : truth) {
          ++total;
          for (std::size_t k = 0; k < r.points.size(); ++k)
            if (!used[k] && std::hypot(r.points[k].x - c.x(), r.points[k].y - c.y()) < 1.5) {
              used[k] = 1;
              ++found;
              break;
            }
        }
        for (char u : used) spurious += !u;
      }
      const double completeness = static_cast<double>(found) / total;
      comp[fi][si] = completeness;
      std::printf("%8.1f %12.3f %10.2f\n", snr, completeness,
                  static_cast<double>(spurious) / frames);
      EXPECT_LE(spurious, frames) << snr;  // < 1 false detection per frame
    }
  }
  // Raw threshold: 5σ on the peak pixel and ≥ 3 pixels above it.
  EXPECT_GT(comp[0][4], 0.95);  // SNR 10
  EXPECT_LT(comp[0][0], 0.05);  // SNR 3
  EXPECT_LT(comp[0][2], 0.2);   // SNR 5
  // Matched filter: SNR gain ≈ 2.3 for σ = 1.2 px stars, all pixels count.
  EXPECT_GT(comp[1][1], 0.95);  // SNR 4
  EXPECT_GT(comp[1][2], 0.99);  // SNR 5
  EXPECT_GT(comp[1][0], 0.4);   // SNR 3 (filtered SNR ≈ 6.8 minus the kernel mismatch)
  EXPECT_LT(comp[1][0], 0.9);   // ... but the threshold is real
  for (int si = 0; si < 5; ++si) EXPECT_GE(comp[1][si], comp[0][si]) << snrs[si];

  // Pure noise: false detections per 1024 × 1024 frame. The filtered noise is correlated
  // (≈ 1M/2.4² resels), so its excursions above 5σ_f are more frequent than the raw image's
  // above 5σ: measured over 300 frames 0.027 per frame at k = 5 (0.010 at 5.25; raw: 0);
  // here 24 frames (at most 2 allowed; expected 0.65).
  for (int fi = 0; fi < 2; ++fi) {
    const DetectionFilter filter = fi == 0 ? DetectionFilter::kNone : DetectionFilter::kPsf;
    int detections = 0;
    const int noise_frames = filter == DetectionFilter::kPsf ? 24 : 6;
    for (int f = 0; f < noise_frames; ++f) {
      auto rng = make_rng(13, static_cast<std::uint64_t>(f));
      Image img(1024, 1024);
      synthetic::add_noise(img, rng, kSky, kRead);
      ExtractOptions o;
      o.detection.filter = filter;
      detections += static_cast<int>(extract_star_points(img, o).points.size());
    }
    const double per_frame = static_cast<double>(detections) / noise_frames;
    std::printf("pure noise 1024x1024, filter %s, k=5: %.3f false detections per frame\n",
                std::string(detection_filter_name(filter)).c_str(), per_frame);
    EXPECT_LE(per_frame, 0.1);
  }
  // Raw threshold at lower k (512 × 512).
  for (double k : {3.0, 4.0}) {
    int detections = 0;
    const int noise_frames = 4;
    for (int f = 0; f < noise_frames; ++f) {
      auto rng = make_rng(13, static_cast<std::uint64_t>(f));
      Image img(512, 512);
      synthetic::add_noise(img, rng, kSky, kRead);
      ExtractOptions o;
      o.detection.filter = DetectionFilter::kNone;
      o.detection.sigma_k = k;
      detections += static_cast<int>(extract_star_points(img, o).points.size());
    }
    const double per_frame = static_cast<double>(detections) / noise_frames;
    std::printf("pure noise 512x512, filter none, k=%.0f: %.2f false detections per frame\n", k,
                per_frame);
    if (k >= 4) {
      EXPECT_LT(per_frame, 2.0);
    }
  }
}

// Centroid RMS with the matched filter's component pixels vs the raw threshold's, same
// frames: within 10 % at high SNR for every method (the CoG's aperture is the filtered
// pixels at >= 5 % of the filtered peak; the windowed methods see nearly the same window).
TEST(Accuracy, MatchedFilterKeepsCentroidAccuracy) {
  const int n = 31, trials = 150;
  const CentroidMethod methods[3] = {CentroidMethod::kCog, CentroidMethod::kIwcog,
                                     CentroidMethod::kGauss};
  std::printf("centroid RMS per axis, px: filter none / psf\n");
  for (double flux : {10000.0, 50000.0, 200000.0}) {
    Errors err[2][3];
    auto rng = make_rng(43, static_cast<std::uint64_t>(flux));
    std::uniform_real_distribution<double> phase(-0.5, 0.5);
    for (int t = 0; t < trials; ++t) {
      const double cx = 15 + phase(rng), cy = 15 + phase(rng);
      Image img(n, n);
      synthetic::add_star(img, cx, cy, kSigma, flux);
      synthetic::add_noise(img, rng, kSky, kRead);
      for (int fi = 0; fi < 2; ++fi)
        for (int m = 0; m < 3; ++m) {
          ExtractOptions o = options_for(methods[m]);
          o.detection.filter = fi == 0 ? DetectionFilter::kNone : DetectionFilter::kPsf;
          StarPoint p;
          if (!nearest(extract_star_points(img, o), cx, cy, 3, p)) {
            ++err[fi][m].missed;
            continue;
          }
          err[fi][m].sum2 += (p.x - cx) * (p.x - cx) + (p.y - cy) * (p.y - cy);
          ++err[fi][m].n;
        }
    }
    std::printf("flux %7.0f: cog %.5f / %.5f, iwcog %.5f / %.5f, gauss %.5f / %.5f\n", flux,
                err[0][0].rms(), err[1][0].rms(), err[0][1].rms(), err[1][1].rms(), err[0][2].rms(),
                err[1][2].rms());
    for (int m = 0; m < 3; ++m) {
      EXPECT_EQ(err[1][m].missed, 0);
      EXPECT_LT(err[1][m].rms(), 1.1 * err[0][m].rms()) << flux << " " << m;
    }
  }
}

}  // namespace
}  // namespace startrail
