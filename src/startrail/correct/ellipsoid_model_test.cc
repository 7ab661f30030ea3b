#include "startrail/correct/ellipsoid_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "startrail/core/error.h"
#include "startrail/correct/synthetic_rotation_test_util.h"

namespace startrail {
namespace {

using ::testing::HasSubstr;
using testing::RotationScene;

std::filesystem::path scratch(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("startrail-ellipsoid-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

std::vector<testing::SceneTrajectory> scene(int stars, double noise, unsigned seed,
                                            int frames = 200) {
  RotationScene sc;
  sc.stars = stars;
  sc.noise_px = noise;
  sc.seed = seed;
  sc.frames = frames;
  auto s = testing::make_rotation_scene(sc);
  EXPECT_EQ(static_cast<int>(s.size()), stars);
  return s;
}

// Distance from (x, y) to the true trajectory (the truth as a dense polyline).
double across_track(const testing::SceneTrajectory& st, double x, double y) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i + 1 < st.true_x.size(); ++i) {
    const double ax = st.true_x[i], ay = st.true_y[i];
    const double dx = st.true_x[i + 1] - ax, dy = st.true_y[i + 1] - ay;
    const double t = std::clamp(((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
    best = std::min(best, std::hypot(x - ax - t * dx, y - ay - t * dy));
  }
  return best;
}

template <typename F>
void expect_error(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no Error thrown (expected one mentioning '" << needle << "')";
  } catch (const Error& e) {
    EXPECT_THAT(std::string(e.what()), HasSubstr(needle));
  }
}

Trajectory parabola_x_of_y(int id, double a, double b, double c, double y0, double y1, int n) {
  Trajectory t;
  t.id = id;
  for (int k = 0; k < n; ++k) {
    StarPoint p;
    p.frame = k;
    p.time_s = k;
    p.y = y0 + (y1 - y0) * k / (n - 1);
    p.x = (a * p.y + b) * p.y + c;
    t.points.push_back(p);
  }
  return t;
}

// ---- steps 1–3 -------------------------------------------------------------------------

// The paper's A1 (x = 6.064e-4 y² + 0.1669 y + 796.36) and A27-like coefficients are
// recovered exactly from points on the curve: the centred/scaled fit converts back to pixels.
TEST(EllipsoidFit, RecoversPixelCoefficientsOfAnExactParabola) {
  const Trajectory t =
      parabola_x_of_y(1, 6.064125277003e-4, 1.6689667394e-1, 796.3594906760, 100, 400, 150);
  const TrajectoryFit f = fit_trajectory(t, {});
  ASSERT_TRUE(f.usable()) << f.refusal;
  EXPECT_EQ(f.points_sampled, 100);
  EXPECT_NEAR(f.x_of_y.q2, 6.064125277003e-4, 1e-15);
  EXPECT_NEAR(f.x_of_y.q1, 1.6689667394e-1, 1e-11);
  EXPECT_NEAR(f.x_of_y.q0, 796.3594906760, 1e-9);
  EXPECT_LT(f.x_of_y.rms_residual_px, 1e-9);
  EXPECT_GT(f.y_of_x.rms_residual_px, 0);  // y(x) is not exactly a parabola
  // The representative point lies on the curve and nearest the y(x) fit.
  EXPECT_NEAR(f.x_bar, (6.064125277003e-4 * f.y_bar + 1.6689667394e-1) * f.y_bar + 796.3594906760,
              1e-9);
}

TEST(EllipsoidFit, SamplingIsStratifiedSeededAndTakesAllOfShortTrajectories) {
  const auto s = scene(1, 0.5, 3, 240);
  const Trajectory& t = s[0].measured;
  EllipsoidFitOptions o;
  const TrajectoryFit a = fit_trajectory(t, o), b = fit_trajectory(t, o);
  EXPECT_EQ(a.coefficients(), b.coefficients());  // same seed: same sample
  o.seed = 2;
  const TrajectoryFit c = fit_trajectory(t, o);
  EXPECT_NE(a.coefficients(), c.coefficients());
  EXPECT_EQ(a.points_sampled, 100);
  o.samples = 500;  // more than the trajectory holds: all 240 points
  EXPECT_EQ(fit_trajectory(t, o).points_sampled, 240);
}

TEST(EllipsoidFit, ConsistencyCheckFollowsTheResiduals) {
  // A diagonal trajectory (slope ~1 in both directions) with isotropic noise: e_x ≈ e_y.
  const auto diag = scene(1, 0.5, 11, 200);
  EllipsoidFitOptions o;
  const TrajectoryFit f = fit_trajectory(diag[0].measured, o);
  ASSERT_TRUE(f.usable()) << f.refusal;
  const double ex = f.x_of_y.rms_residual_px, ey = f.y_of_x.rms_residual_px;
  const bool expected = std::abs(ex - ey) <= std::max(0.1, 0.5 * std::min(ex, ey));
  EXPECT_EQ(f.consistent, expected);
  // Noise only along x on an exact parabola x(y): e_x > 0, e_y ≈ |dy/dx| e_x; with a steep
  // y(x) (slope ~3) the residuals disagree.
  Trajectory t = parabola_x_of_y(1, 1e-4, 0.3, 400, 100, 700, 200);
  for (std::size_t i = 0; i < t.points.size(); ++i) t.points[i].x += (i % 2 ? 1.0 : -1.0);
  const TrajectoryFit g = fit_trajectory(t, o);
  ASSERT_TRUE(g.usable()) << g.refusal;
  EXPECT_NEAR(g.x_of_y.rms_residual_px, 1.0, 0.05);
  EXPECT_GT(g.y_of_x.rms_residual_px, 2 * g.x_of_y.rms_residual_px);
  EXPECT_FALSE(g.consistent);
}

TEST(EllipsoidFit, DegenerateTrajectoriesAreRefusedWithTheReason) {
  EllipsoidFitOptions o;
  // Too short.
  EXPECT_THAT(fit_trajectory(parabola_x_of_y(1, 1e-4, 0.5, 300, 100, 110, 5), o).refusal,
              HasSubstr("too short"));
  // Repeated points: one position over and over.
  Trajectory rep = parabola_x_of_y(2, 0, 0, 300, 100, 100, 50);
  EXPECT_THAT(fit_trajectory(rep, o).refusal, HasSubstr("repeated points"));
  // Straight along x (y constant): x(y) is undefined.
  Trajectory horiz;
  horiz.id = 3;
  for (int k = 0; k < 50; ++k) horiz.points.push_back(StarPoint{k, double(k), 100.0 + 4 * k, 500});
  EXPECT_THAT(fit_trajectory(horiz, o).refusal, HasSubstr("straight along x"));
  // Nearly straight along x: y varies by 1 px over 200 px: x(y) is hopelessly steep.
  Trajectory nearly = horiz;
  for (auto& p : nearly.points) p.y = 500 + 1e-3 * (p.x - 200) + 1e-5 * (p.x - 200) * (p.x - 200);
  const TrajectoryFit nf = fit_trajectory(nearly, o);
  EXPECT_THAT(nf.refusal, HasSubstr("nearly straight along x"));
  EXPECT_GT(nf.x_of_y.max_abs_slope, o.max_slope);
  // NaN is bad input, not a refusal.
  Trajectory bad = parabola_x_of_y(4, 1e-4, 0.5, 300, 100, 400, 50);
  bad.points[7].y = std::nan("");
  expect_error([&] { fit_trajectory(bad, o); }, "non-finite");
}

// ---- step 4: fit, update, merge, persistence -------------------------------------------

TEST(EllipsoidModel,
     SixExactTrajectoriesInterpolateAndTheirLevelSetsMeetAtTheRepresentativePoints) {
  const auto s = scene(6, 0, 21);
  EllipsoidFitSummary summary;
  const EllipsoidModel m = EllipsoidModel::fit(testing::measured(s), {}, &summary);
  EXPECT_EQ(summary.used, 6);
  EXPECT_EQ(m.trajectories_used(), 6);
  for (const TrajectoryFit& f : summary.trajectories) {
    const TrajectoryCoefficients k = f.coefficients(), pred = m.predict(f.x_bar, f.y_bar);
    for (std::size_t i = 0; i < 6; ++i)
      EXPECT_NEAR(pred[i], k[i], 1e-7 * std::max(1.0, std::abs(k[i]))) << kCoefficientNames[i];
    // All six level sets pass through (x̄, ȳ): all 15 pairs meet there.
    const PointCorrection c = m.correct_point(f.x_bar + 0.7, f.y_bar - 0.4, k, 2.0);
    EXPECT_EQ(c.status, CorrectionStatus::kCorrected);
    EXPECT_EQ(c.candidates, 15);
    EXPECT_NEAR(c.x, f.x_bar, 1e-5);
    EXPECT_NEAR(c.y, f.y_bar, 1e-5);
    EXPECT_LT(c.sigma, 1e-5);
  }
  for (double r : summary.surface_rms) EXPECT_LT(r, 1e-6);
}

TEST(EllipsoidModel, SurfacesInPaperFormReproduceThePrediction) {
  const auto s = scene(9, 0.3, 5);
  const EllipsoidModel m = EllipsoidModel::fit(testing::measured(s));
  for (int k = 0; k < 6; ++k) {
    const auto [kk, mm, nn, pp, qq, ll] = m.surface(k);
    for (double x : {10.0, 500.0, 1000.0})
      for (double y : {30.0, 700.0}) {
        const double v = kk * x * x + mm * y * y + nn * x * y + pp * x + qq * y + ll;
        const double want = m.predict(x, y)[static_cast<std::size_t>(k)];
        EXPECT_NEAR(v, want, 1e-9 * std::max(1.0, std::abs(want)));
      }
  }
}

void expect_same_model(const EllipsoidModel& a, const EllipsoidModel& b) {
  EXPECT_EQ(a.trajectories_used(), b.trajectories_used());
  for (double x : {0.0, 256.0, 700.0, 1023.0})
    for (double y : {0.0, 333.0, 1023.0}) {
      const auto pa = a.predict(x, y), pb = b.predict(x, y);
      for (std::size_t i = 0; i < 6; ++i)
        EXPECT_NEAR(pa[i], pb[i], 1e-9 * std::max(1.0, std::abs(pa[i]))) << kCoefficientNames[i];
    }
}

TEST(EllipsoidModel, UpdateAndMergeEqualOneFit) {
  const auto s = scene(14, 0.5, 9);
  std::vector<Trajectory> all = testing::measured(s);
  const std::vector<Trajectory> a(all.begin(), all.begin() + 7), b(all.begin() + 7, all.end());
  const EllipsoidModel whole = EllipsoidModel::fit(all);
  EllipsoidModel merged = EllipsoidModel::fit(a);
  merged.merge(EllipsoidModel::fit(b));
  expect_same_model(whole, merged);
  EllipsoidModel updated = EllipsoidModel::fit(a);
  updated.update(b);
  expect_same_model(whole, updated);
  // A failed update leaves the model as it was.
  EllipsoidModel kept = EllipsoidModel::fit(a);
  Trajectory bad = b[0];
  bad.points[3].x = std::numeric_limits<double>::infinity();
  expect_error([&] { kept.update({bad}); }, "non-finite");
  expect_same_model(kept, EllipsoidModel::fit(a));
}

TEST(EllipsoidModel, SaveLoadRoundTripAndRefusesOtherFormatsVersionsAndSizes) {
  const auto s = scene(8, 0.5, 4);
  const EllipsoidModel m = EllipsoidModel::fit(testing::measured(s));
  const auto path = scratch("model.json");
  m.save(path);
  const EllipsoidModel back = EllipsoidModel::load(path);
  expect_same_model(m, back);
  EXPECT_TRUE(back.has_normal_equations());
  EXPECT_EQ(back.fit_options().samples, 100);
  EllipsoidModel twice = back;
  twice.merge(m);  // the loaded normal equations are usable
  EXPECT_EQ(twice.trajectories_used(), 16);

  nlohmann::json j = m.to_json();
  EXPECT_EQ(j["format"], "startrail-ellipsoid-model");
  EXPECT_EQ(j["version"], 1);
  auto bad = j;
  bad["format"] = "startrail-kinematic-model";
  expect_error([&] { EllipsoidModel::from_json(bad, "m.json"); }, "m.json: format is");
  bad = j;
  bad["version"] = 2;
  expect_error([&] { EllipsoidModel::from_json(bad, "m.json"); }, "version 2 is not supported");
  bad = j;
  bad["frame_surfaces"][2][1] = "x";
  expect_error([&] { EllipsoidModel::from_json(bad, "m.json"); }, "frame_surfaces");
  bad = j;
  bad.erase("image");
  expect_error([&] { EllipsoidModel::from_json(bad, "m.json"); }, "image");
  {
    std::ofstream(scratch("broken.json")) << "{ not json";
    expect_error([&] { EllipsoidModel::load(scratch("broken.json")); }, "not valid JSON");
  }
  expect_error([&] { EllipsoidModel::load(scratch("missing.json")); }, "cannot open");

  // Image size: a model of 1024 x 1024 refuses other sizes and points outside its image.
  expect_error([&] { m.require_image_size(2048, 2048); }, "does not match");
  EllipsoidFitOptions o;
  o.image_width = o.image_height = 2048;
  std::vector<Trajectory> big = testing::measured(s);
  for (auto& t : big)
    for (auto& p : t.points) p.x += 1000;
  const EllipsoidModel m2048 = EllipsoidModel::fit(big, o);
  EllipsoidModel copy = m;
  expect_error([&] { copy.merge(m2048); }, "cannot merge a 2048 x 2048 model");
  expect_error([&] { m.correct(big); }, "outside the model's 1024 x 1024 image");
}

TEST(EllipsoidModel, RefusesTooFewTrajectoriesNamingTheRefusedOnes) {
  const auto s = scene(6, 0.5, 2);
  std::vector<Trajectory> t = testing::measured(s);
  t.pop_back();
  expect_error([&] { EllipsoidModel::fit(t); }, "at least 6 usable trajectories, got 5 of 5");
  t.push_back(parabola_x_of_y(99, 1e-4, 0.5, 300, 100, 104, 6));  // too short
  expect_error([&] { EllipsoidModel::fit(t); }, "trajectory 99: too short");
  expect_error([&] { EllipsoidModel::fit({}); }, "got 0 of 0");
}

TEST(EllipsoidModel, PublishedSurfacesCorrectButCannotBeUpdated) {
  std::array<std::array<double, 6>, 6> surf{};
  for (auto& s : surf) s[5] = 1;  // constant surfaces
  EllipsoidModel m = EllipsoidModel::from_surfaces(surf, 1024, 1024);
  EXPECT_FALSE(m.has_normal_equations());
  expect_error([&] { m.update(testing::measured(scene(6, 0, 1))); }, "published surfaces");
  EXPECT_NEAR(m.predict(3, 4)[2], 1, 1e-12);
  // Save/load keeps it.
  m.save(scratch("published.json"));
  EXPECT_NEAR(EllipsoidModel::load(scratch("published.json")).predict(100, 900)[4], 1, 1e-12);
}

// ---- step 5 against truth --------------------------------------------------------------

TEST(EllipsoidCorrect, StatusesAndBadInput) {
  const auto s = scene(6, 0.3, 8);
  std::vector<Trajectory> tracks = testing::measured(s);
  const EllipsoidModel m = EllipsoidModel::fit(tracks);
  tracks.push_back(parabola_x_of_y(50, 1e-4, 0.5, 300, 100, 104, 5));  // too short: not_fitted
  const EllipsoidCorrection c = m.correct(tracks);
  ASSERT_EQ(c.points.size(), 6 * 200 + 5u);
  EXPECT_EQ(c.summary.points, 6 * 200 + 5);
  EXPECT_EQ(c.summary.not_fitted, 5);
  EXPECT_EQ(c.summary.trajectories_refused, 1);
  EXPECT_EQ(c.summary.corrected + c.summary.no_candidate + c.summary.not_fitted, c.summary.points);
  EXPECT_GT(c.summary.corrected, 0);
  for (const CorrectedPoint& p : c.points) {
    if (p.status == CorrectionStatus::kCorrected) {
      EXPECT_LE(std::abs(p.x_corr - p.point.x), 2.0);
      EXPECT_LE(std::abs(p.y_corr - p.point.y), 2.0);
    } else {
      EXPECT_EQ(p.x_corr, p.point.x);  // kept
      EXPECT_EQ(p.y_corr, p.point.y);
    }
    if (p.trajectory == 50) {
      EXPECT_EQ(p.status, CorrectionStatus::kNotFitted);
    }
  }
  EllipsoidCorrectOptions o;
  o.window = 5;
  expect_error([&] { m.correct(tracks, o); }, "window must be 0");
  o.window = 0;
  o.epsilon_px = -1;
  expect_error([&] { m.correct(tracks, o); }, "epsilon");
  tracks[0].points[0].y = std::nan("");
  expect_error([&] { m.correct(tracks); }, "trajectory 1, frame 0: non-finite");
}

// The property the paper's method has on exact rotation data (J = 6, whole-trajectory κ_A,
// ε = 2 px): a corrected point moves onto the representative point of its trajectory, which
// lies closer to the true trajectory (across-track) than the measured point. Along the track
// it moves up to ε, so the position error does not shrink: the test records both, over 5
// scenes (src/startrail/correct/README.md quotes the figures).
TEST(EllipsoidCorrect, MovesTowardTheTrueTrajectoryButNotTheTruePosition) {
  for (double noise : {0.3, 1.0}) {
    double across_before = 0, across_after = 0, pos_before = 0, pos_after = 0;
    int n = 0;
    for (unsigned seed = 1; seed <= 5; ++seed) {
      const auto s = scene(6, noise, 100 + seed);
      const std::vector<Trajectory> tracks = testing::measured(s);
      const EllipsoidCorrection c = EllipsoidModel::fit(tracks).correct(tracks);
      std::size_t k = 0;
      for (const auto& st : s)
        for (std::size_t i = 0; i < st.true_x.size(); ++i, ++k) {
          const CorrectedPoint& p = c.points[k];
          if (p.status != CorrectionStatus::kCorrected) continue;
          across_before += std::pow(across_track(st, p.point.x, p.point.y), 2);
          across_after += std::pow(across_track(st, p.x_corr, p.y_corr), 2);
          pos_before +=
              std::pow(p.point.x - st.true_x[i], 2) + std::pow(p.point.y - st.true_y[i], 2);
          pos_after += std::pow(p.x_corr - st.true_x[i], 2) + std::pow(p.y_corr - st.true_y[i], 2);
          ++n;
        }
    }
    ASSERT_GT(n, 20);
    const double ab = std::sqrt(across_before / n), aa = std::sqrt(across_after / n);
    const double pb = std::sqrt(pos_before / n), pa = std::sqrt(pos_after / n);
    std::printf(
        "noise %.1f px: %d corrected points; across-track RMS %.3f -> %.3f px, "
        "position RMS %.3f -> %.3f px\n",
        noise, n, ab, aa, pb, pa);
    EXPECT_LT(aa, 0.9 * ab);  // measured: 0.27 -> 0.22 px (0.3 px noise), 0.72 -> 0.54 px (1 px)
    EXPECT_GT(pa, pb);        // recorded: the position error grows (along-track move up to ε)
  }
}

}  // namespace
}  // namespace startrail
