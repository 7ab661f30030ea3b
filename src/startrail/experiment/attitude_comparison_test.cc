// The attitude before / after correction (attitude_comparison.h) against the simulator's
// truth: the true positions give the true attitude; a known shift of the points turns the
// boresight by the known angle; independent centroid noise of a known σ gives the error the
// covariance predicts, and so does the extractor's σ through the real chain. Small settings
// (a small database, a few rendered frames).
#include "startrail/experiment/attitude_comparison.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "startrail/core/error.h"
#include "startrail/core/random.h"
#include "startrail/experiment/correction_method.h"
#include "startrail/simulate/frame_renderer.h"

namespace startrail {
namespace {

// A database quick to build (≈ 120k patterns): enough for the paper preset's ≈ 45 stars.
AttitudeComparisonOptions small_database() {
  AttitudeComparisonOptions o;
  o.max_vmag = 6.0;
  o.pattern_stars_per_fov = 6;
  return o;
}

bool catalog_missing(const Error& e) {
  return std::string(e.what()).find("catalog") != std::string::npos ||
         std::string(e.what()).find("stars_") != std::string::npos;
}

// Every trajectory point moved by (dx, dy) px, called corrected.
std::vector<CorrectedPoint> shifted(const std::vector<Trajectory>& tracks, double dx, double dy) {
  std::vector<CorrectedPoint> out = uncorrected_points(tracks, CorrectionStatus::kCorrected);
  for (CorrectedPoint& p : out) {
    p.x_corr += dx;
    p.y_corr += dy;
  }
  return out;
}

TEST(AttitudeComparison, TruePositionsGiveTheTrueAttitudeAndAShiftTurnsTheBoresight) {
  ScenarioConfig c = scenario_preset("paper");
  c.seed = c.attitude.seed = 3;
  c.imaging.frames = 6;
  ChainResult chain;
  AttitudeComparisonOptions o = small_database();
  AttitudeDatabaseCache cache(o);
  const PatternDatabase* db = nullptr;
  try {
    chain = run_chain(c);
    db = &cache.for_scenario(c);
  } catch (const Error& e) {
    if (catalog_missing(e)) GTEST_SKIP() << e.what();
    throw;
  }
  // The cache builds once per camera, whatever the number of data sets.
  EXPECT_EQ(&cache.for_scenario(c), db);
  EXPECT_EQ(cache.builds(), 1);

  // A shift of 0.5 px along +x turns the boresight by 0.5 px (≈ 35.7″); no roll.
  const double shift_px = 0.5;
  const std::vector<CorrectedPoint> shift = shifted(chain.trajectories, shift_px, 0);
  // Nothing corrected: a method that gives up keeps every point as measured.
  const std::vector<CorrectedPoint> none =
      uncorrected_points(chain.trajectories, CorrectionStatus::kNoCandidate);
  const DatasetAttitude a = compare_attitude(chain, {{"shift", &shift}, {"none", &none}}, *db, o);

  ASSERT_EQ(a.truth.size(), 6u);
  EXPECT_EQ(a.frames_identified, 6);
  EXPECT_EQ(a.corrected_unmatched, 0);  // corrected points are the extracted ones
  EXPECT_EQ(a.true_missing, 0);
  ASSERT_EQ(a.variants.size(), 4u);
  EXPECT_EQ(a.variants[0].name, kUncorrectedVariant);
  EXPECT_EQ(a.variants[1].name, "shift");
  EXPECT_EQ(a.variants[3].name, kTruePositionsVariant);

  const AttitudeEvaluation& truth = a.variant(kTruePositionsVariant)->evaluation;
  EXPECT_EQ(truth.solved, 6);
  EXPECT_DOUBLE_EQ(truth.fraction_solved, 1.0);
  EXPECT_LT(truth.total.max, 0.01);  // arcsec: the floor of catalog, aberration and estimator
  for (double q : truth.mean_abs_q) EXPECT_LT(q, 1e-9);

  const AttitudeVariant& before = *a.variant(kUncorrectedVariant);
  EXPECT_EQ(before.stars_moved, 0);
  EXPECT_GT(before.stars, 6 * 30);               // ≈ 45 stars per frame identified
  EXPECT_GT(before.evaluation.cross.rms, 0.01);  // centroid errors of 0.05 px: ≈ 0.5″
  EXPECT_LT(before.evaluation.cross.rms, 5.0);
  EXPECT_TRUE(std::isnan(before.fraction_frames_improved));

  // "none" moved nothing: bit-identical attitudes.
  const AttitudeVariant& unchanged = *a.variant("none");
  EXPECT_EQ(unchanged.stars_moved, 0);
  ASSERT_EQ(unchanged.frames.size(), before.frames.size());
  for (std::size_t i = 0; i < before.frames.size(); ++i)
    EXPECT_EQ(unchanged.frames[i].q.coeffs(), before.frames[i].q.coeffs());

  const AttitudeVariant& s = *a.variant("shift");
  // One identification for all rows: the same frames and stars in every variant.
  EXPECT_EQ(s.stars, before.stars);
  EXPECT_EQ(a.variant(kTruePositionsVariant)->stars, before.stars);
  ASSERT_EQ(s.frames.size(), before.frames.size());
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    EXPECT_EQ(s.frames[i].frame, before.frames[i].frame);
    EXPECT_EQ(s.frames[i].matched, before.frames[i].matched);
  }
  // Edge points (truncated star images) are not used by any row.
  int edge = 0;
  for (const StarPoint& p : chain.points) edge += (p.flags & kFlagEdge) != 0;
  EXPECT_EQ(a.points_dropped_edge, edge);
  const double moved = static_cast<double>(s.stars_moved) / s.stars;
  EXPECT_GT(moved, 0.8);  // matched stars off every trajectory keep their position
  const double expected = shift_px * c.camera.pixel_scale_arcsec();
  EXPECT_NEAR(s.evaluation.cross.mean, expected, 0.05 * expected);  // pinhole: 1 % less off-centre
  EXPECT_LT(s.evaluation.roll.rms, 0.2 * expected);
  // The position errors against the truth: the shift is the common part of every frame.
  EXPECT_NEAR(s.star_error_common_rms_px, shift_px, 0.05);
  EXPECT_LT(before.star_error_common_rms_px, 0.05);
  EXPECT_GT(before.star_error_rms_px, 0.0);
  EXPECT_EQ(a.variant(kTruePositionsVariant)->star_error_rms_px, 0.0);

  // Reserved names are refused.
  EXPECT_THROW(compare_attitude(chain, {{kUncorrectedVariant, &shift}}, *db, o), Error);

  // One identification re-estimated twice (as a sweep's cells do): the same rows as
  // compare_attitude, whatever the other variants; stars of another chain are refused.
  const auto stars = std::make_shared<const AttitudeStars>(identify_attitude_stars(chain, *db, o));
  EXPECT_EQ(stars->frames_identified, 6);
  const DatasetAttitude once = reestimate_attitude(chain, stars, {{"shift", &shift}});
  const DatasetAttitude twice = reestimate_attitude(chain, stars, {});
  EXPECT_EQ(once.stars, stars);
  EXPECT_EQ(twice.variants.size(), 2u);  // uncorrected, true-positions
  EXPECT_EQ(once.stars_rejected, a.stars_rejected);
  for (const DatasetAttitude* x : {&once, &twice}) {
    const AttitudeVariant& u = *x->variant(kUncorrectedVariant);
    ASSERT_EQ(u.frames.size(), before.frames.size());
    for (std::size_t i = 0; i < u.frames.size(); ++i)
      EXPECT_EQ(u.frames[i].q.coeffs(), before.frames[i].q.coeffs());
  }
  EXPECT_EQ(once.variant("shift")->evaluation.cross.rms, s.evaluation.cross.rms);
  ChainResult other = chain;
  other.points.pop_back();
  EXPECT_THROW(reestimate_attitude(other, stars, {}), Error);
  EXPECT_THROW(reestimate_attitude(chain, nullptr, {}), Error);
}

TEST(AttitudeComparison, CovariancePredictsTheErrorOfIndependentCentroidNoise) {
  // Points at the true positions plus Gaussian noise of a known σ (no rendering): the attitude
  // error must be what the Shuster covariance of the weights predicts (issue 7: within 20 %).
  ScenarioConfig c = scenario_preset("paper");
  c.seed = c.attitude.seed = 5;
  c.imaging.frames = 120;
  c.noise.mode = NoiseMode::kNone;  // truth without rendering an image
  AttitudeComparisonOptions o = small_database();
  AttitudeDatabaseCache cache(o);
  ChainResult chain;
  const PatternDatabase* db = nullptr;
  try {
    const FrameRenderer renderer = FrameRenderer::create(c);
    chain.config = c;
    const double sigma_px = 0.25;
    std::normal_distribution<double> noise(0, sigma_px);
    for (int f = 0; f < c.imaging.frames; ++f) {
      std::vector<StarTruth> stars;
      chain.frames.push_back(renderer.frame_truth(f, &stars));
      auto rng = make_rng(c.seed, static_cast<std::uint64_t>(f));
      for (const StarTruth& t : stars) {
        TruthStar ts;
        ts.frame = f;
        ts.hip = t.hip;
        ts.vmag = t.vmag;
        ts.x_mid = t.x_mid;
        ts.y_mid = t.y_mid;
        ts.x_avg = t.x_avg;
        ts.y_avg = t.y_avg;
        ts.photons = t.photons;
        chain.truth.push_back(ts);
        StarPoint p;
        p.frame = f;
        p.time_s = chain.frames.back().time_s;
        p.x = t.x_mid + noise(rng);
        p.y = t.y_mid + noise(rng);
        p.flux = t.photons;
        p.sigma_xy = sigma_px;
        if (c.camera.in_image({p.x, p.y})) chain.points.push_back(p);
      }
    }
    db = &cache.for_scenario(c);
  } catch (const Error& e) {
    if (catalog_missing(e)) GTEST_SKIP() << e.what();
    throw;
  }
  const DatasetAttitude a = compare_attitude(chain, {}, *db, o);
  EXPECT_EQ(a.frames_identified, c.imaging.frames);
  const AttitudeEvaluation& e = a.variant(kUncorrectedVariant)->evaluation;
  ASSERT_EQ(e.solved, c.imaging.frames);
  EXPECT_EQ(e.worse_than_1_deg, 0);
  ASSERT_GT(e.predicted_cross_rms, 0);
  ASSERT_GT(e.predicted_roll_rms, 0);
  EXPECT_NEAR(e.cross.rms / e.predicted_cross_rms, 1.0, 0.2);
  EXPECT_NEAR(e.roll.rms / e.predicted_roll_rms, 1.0, 0.2);
  // And the true positions of the same stars still give the true attitude.
  EXPECT_LT(a.variant(kTruePositionsVariant)->evaluation.total.max, 0.01);
}

TEST(AttitudeComparison, CovarianceFromTheExtractedSigmaPredictsTheRealChainError) {
  // The real chain (render → extract → identify → estimate) on the paper preset: the attitude
  // error against the truth must be what the covariance of the extractor's σ predicts, within
  // 20 % (issue 7), a-priori and a-posteriori. 120 frames of one seed (the ratio's scatter
  // over seeds at 300 frames is ±0.03 cross, ±0.04 roll: bench/attitude_covariance_experiment).
  ScenarioConfig c = scenario_preset("paper");
  c.seed = c.attitude.seed = 7;
  c.imaging.frames = 120;
  AttitudeComparisonOptions o = small_database();
  AttitudeDatabaseCache cache(o);
  ChainResult chain;
  const PatternDatabase* db = nullptr;
  try {
    chain = run_chain(c);
    db = &cache.for_scenario(c);
  } catch (const Error& e) {
    if (catalog_missing(e)) GTEST_SKIP() << e.what();
    throw;
  }
  const DatasetAttitude a = compare_attitude(chain, {}, *db, o);
  EXPECT_EQ(a.frames_identified, c.imaging.frames);
  const AttitudeVariant& v = *a.variant(kUncorrectedVariant);
  const AttitudeEvaluation& e = v.evaluation;
  ASSERT_EQ(e.solved, c.imaging.frames);
  EXPECT_EQ(e.worse_than_1_deg, 0);
  EXPECT_GT(static_cast<double>(v.stars) / e.solved, 35);  // ≈ 44 stars per frame used
  ASSERT_GT(e.predicted_cross_rms, 0);
  ASSERT_GT(e.predicted_roll_rms, 0);
  std::printf(
      "measured / predicted: cross %.3f (a-posteriori %.3f), roll %.3f (%.3f); "
      "chi2/dof %.3f\n",
      e.cross.rms / e.predicted_cross_rms, e.cross.rms / v.posterior_cross_rms_arcsec,
      e.roll.rms / e.predicted_roll_rms, e.roll.rms / v.posterior_roll_rms_arcsec,
      v.reduced_chi2_mean);
  EXPECT_NEAR(e.cross.rms / e.predicted_cross_rms, 1.0, 0.2);
  EXPECT_NEAR(e.roll.rms / e.predicted_roll_rms, 1.0, 0.2);
  EXPECT_NEAR(e.cross.rms / v.posterior_cross_rms_arcsec, 1.0, 0.2);
  EXPECT_NEAR(e.roll.rms / v.posterior_roll_rms_arcsec, 1.0, 0.2);
  EXPECT_NEAR(v.reduced_chi2_mean, 1.0, 0.2);
  // Hardly any star is an outlier when the σ is right (5 σ: 4e-6 per star).
  EXPECT_LT(a.stars_rejected, v.stars / 200);
}

}  // namespace
}  // namespace startrail
