// The `paper` presets against the paper's own fitted trajectories (Sensors 2018, 18, 4259,
// Eq. 3–4): x = a·y² + b·y + c with a = 1.5e-3 … 7.7e-3, b = 0.42 … 1.69, and
// y = a'·x² + b'·x + c' with a' = −8.1e-4 … −6.5e-4 (−7.4e-5 for one, likely a misprint of
// −7.4e-4), b' = 1.06 … 1.49. Those six arcs lie in the upper left of the image, 306–429 px
// long, with a common centre of curvature at (1093, −860) px (±50 px).
//
// The coefficients depend on where an arc lies (b is the slope dx/dy extrapolated to y = 0,
// …), so only arcs in the paper's part of the image can match them; the test takes the
// preset's noise-free trajectories whose middle lies in the box of the paper's arc middles
// (x 250–725, y 30–280). Measured (truth of 300 frames): paper 4, paper-0702 4, paper-0712 7
// such arcs; their a' reaches −9.6e-4 and b' 1.55 for arcs cut short by the top edge (closer
// to the axis, more curved), and the x(y) fit of a steep arc (dx/dy > 2) has a up to 1.1e-2
// and b down to −1.2 — so the test asserts the exact ranges for the long arcs (≥ 250 px, as
// the paper's) of the 2 June presets and the ranges widened by 25 % of their span for all.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/simulate/frame_renderer.h"
#include "startrail/simulate/scenario.h"

namespace startrail {
namespace {

struct Quadratic {
  double a = 0, b = 0, c = 0;  // v = a·u² + b·u + c, pixels
  double operator()(double u) const { return (a * u + b) * u + c; }
};

// Least squares v = a u² + b u + c in centred, scaled u (for conditioning), back in pixels.
Quadratic fit_quadratic(const std::vector<double>& u, const std::vector<double>& v) {
  const double n = static_cast<double>(u.size());
  double mean = 0;
  for (double x : u) mean += x / n;
  double scale = 0;
  for (double x : u) scale = std::max(scale, std::fabs(x - mean));
  Eigen::MatrixXd A(u.size(), 3);
  Eigen::VectorXd y(u.size());
  for (std::size_t i = 0; i < u.size(); ++i) {
    const double t = (u[i] - mean) / scale;
    A.row(static_cast<Eigen::Index>(i)) << t * t, t, 1.0;
    y(static_cast<Eigen::Index>(i)) = v[i];
  }
  const Eigen::Vector3d k = A.colPivHouseholderQr().solve(y);
  Quadratic q;
  q.a = k(0) / (scale * scale);
  q.b = k(1) / scale - 2 * k(0) * mean / (scale * scale);
  q.c = k(0) * mean * mean / (scale * scale) - k(1) * mean / scale + k(2);
  return q;
}

struct Arc {
  long long hip = 0;
  std::vector<double> x, y;
  Quadratic x_of_y, y_of_x;
  double length_px = 0;
  Eigen::Vector2d middle, centre;  // middle point; centre of curvature of y(x) there
  double radius_px = 0;            // radius of curvature of y(x) at the middle
};

// Noise-free trajectories (mid-exposure truth) of every star seen in ≥ min_points frames.
std::vector<Arc> preset_arcs(const std::string& preset, std::size_t min_points) {
  ScenarioConfig c = scenario_preset(preset);
  c.noise.mode = NoiseMode::kNone;  // the truth does not depend on the noise
  const FrameRenderer r = FrameRenderer::create(c);
  std::map<long long, Arc> by_hip;
  for (int f = 0; f < c.imaging.frames; ++f) {
    std::vector<StarTruth> stars;
    r.frame_truth(f, &stars);
    for (const StarTruth& s : stars) {
      Arc& a = by_hip[s.hip];
      a.hip = s.hip;
      a.x.push_back(s.x_mid);
      a.y.push_back(s.y_mid);
    }
  }
  std::vector<Arc> arcs;
  for (auto& [hip, a] : by_hip) {
    if (a.x.size() < min_points) continue;
    a.x_of_y = fit_quadratic(a.y, a.x);
    a.y_of_x = fit_quadratic(a.x, a.y);
    for (std::size_t i = 1; i < a.x.size(); ++i)
      a.length_px += std::hypot(a.x[i] - a.x[i - 1], a.y[i] - a.y[i - 1]);
    const std::size_t m = a.x.size() / 2;
    a.middle = {a.x[m], a.y[m]};
    const double slope = 2 * a.y_of_x.a * a.x[m] + a.y_of_x.b;  // dy/dx
    const double k = (1 + slope * slope) / (2 * a.y_of_x.a);
    a.centre = {a.x[m] - slope * k, a.y[m] + k};
    a.radius_px = std::pow(1 + slope * slope, 1.5) / std::fabs(2 * a.y_of_x.a);
    arcs.push_back(a);
  }
  return arcs;
}

bool in_paper_region(const Arc& a) {
  return a.middle.x() >= 250 && a.middle.x() <= 725 && a.middle.y() >= 30 && a.middle.y() <= 280;
}

struct Range {
  double lo, hi;
  bool contains(double v, double widen = 0) const {
    const double w = widen * (hi - lo);
    return v >= lo - w && v <= hi + w;
  }
};
constexpr Range kA{1.5e-3, 7.7e-3}, kB{0.42, 1.69}, kAp{-8.1e-4, -6.5e-4}, kBp{1.06, 1.49};

class PaperPreset : public ::testing::TestWithParam<const char*> {};

TEST_P(PaperPreset, ReproducesThePapersTrajectories) {
  std::vector<Arc> arcs;
  try {
    arcs = preset_arcs(GetParam(), 100);
  } catch (const Error& e) {
    GTEST_SKIP() << "no star catalog: " << e.what();
  }
  // Many long trajectories (the model needs ≥ 6; 43–50 measured).
  EXPECT_GE(arcs.size(), 30u);
  int region = 0, long_in_range = 0;
  for (const Arc& a : arcs) {
    // Rigid rotation about one axis: every arc of the upper half curves about the paper's
    // centre (1093, −860) (the paper's own six: within 50 px of it; ours within 150 px over
    // arcs 0–512 px from the top, whose middles are 900–1,700 px from the axis).
    if (a.middle.y() < 512) {
      EXPECT_LT((a.centre - Eigen::Vector2d(1093, -860)).norm(), 150)
          << GetParam() << " hip " << a.hip << " centre " << a.centre.transpose();
    }
    if (!in_paper_region(a)) continue;
    ++region;
    SCOPED_TRACE(::testing::Message() << GetParam() << " hip " << a.hip << " middle "
                                      << a.middle.transpose() << " length " << a.length_px);
    EXPECT_GE(a.radius_px, 900);  // the paper's arcs: 907–1,429 px at their middles
    EXPECT_LE(a.radius_px, 1500);
    EXPECT_TRUE(kA.contains(a.x_of_y.a, 0.25) ||
                std::fabs(2 * a.x_of_y.a * a.middle.y() + a.x_of_y.b) > 2)
        << "a = " << a.x_of_y.a;
    EXPECT_TRUE(kAp.contains(a.y_of_x.a, 1.0)) << "a' = " << a.y_of_x.a;
    EXPECT_TRUE(kBp.contains(a.y_of_x.b, 0.25)) << "b' = " << a.y_of_x.b;
    const bool all_in = kA.contains(a.x_of_y.a) && kB.contains(a.x_of_y.b) &&
                        kAp.contains(a.y_of_x.a, 0.25) && kBp.contains(a.y_of_x.b);
    if (a.length_px >= 250 && all_in) ++long_in_range;
  }
  EXPECT_GE(region, 3) << GetParam();
  if (std::string(GetParam()) != "paper-0712") {
    EXPECT_GE(long_in_range, 2) << GetParam();
  }
}

INSTANTIATE_TEST_SUITE_P(Presets, PaperPreset,
                         ::testing::Values("paper", "paper-0702", "paper-0712"));

TEST(PaperPreset, MountingIsThePapersAxisAngleAndClearOfEarthAndSun) {
  const ScenarioConfig c = scenario_preset("paper");
  // The rotation axis of the Earth-pointing body is the orbit normal (body ∓y): its image is
  // f·tan 27.3° = 1490 px from the centre, 23° right of "up", at the paper's (1093, −860).
  const Eigen::Vector3d axis = c.attitude.body_to_sensor * Eigen::Vector3d::UnitY();
  EXPECT_NEAR(std::acos(axis.z()) * kRadToDeg, kPaperAxisAngleDeg, 1e-9);
  const double f = c.camera.focal_px();
  const Eigen::Vector2d img(c.camera.principal_x() + f * axis.x() / axis.z(),
                            c.camera.principal_y() + f * axis.y() / axis.z());
  EXPECT_NEAR(img.x(), 1093, 5);
  EXPECT_NEAR(img.y(), -860, 5);
  for (const char* name : {"paper", "paper-0702", "paper-0712"}) {
    const ScenarioConfig p = scenario_preset(name);
    const AttitudeProfile prof(p.attitude, KeplerOrbit(p.orbit, p.orbit_options), p.start_jd());
    for (int f2 = 0; f2 < p.imaging.frames; f2 += 50) {
      const double t = p.frame_time_s(f2);
      // 90 + 27.3 − 68.0 = 49.3° above the Earth's limb; the Sun far behind.
      EXPECT_NEAR(prof.earth_limb_margin_deg(t), 49.3, 0.5) << name;
      EXPECT_GT(prof.sun_angle_deg(t), 80) << name;
      // The body turns at the orbital rate about the orbit normal: 0.0634 °/s.
      EXPECT_NEAR(prof.angular_rate_deg_s(t), 0.0634, 0.0005) << name;
    }
  }
  EXPECT_THROW(paper_mounting(0, 0), Error);
  EXPECT_THROW(paper_mounting(95, 0), Error);
}

TEST(PaperPreset, FlatPresetKeepsTheOldGeometry) {
  const ScenarioConfig c = scenario_preset("paper-flat");
  const Eigen::Vector3d axis = c.attitude.body_to_sensor * Eigen::Vector3d::UnitY();
  EXPECT_NEAR(std::acos(std::fabs(axis.z())) * kRadToDeg, 45.0, 1e-9);
  EXPECT_EQ(c.noise.snr_reference, SnrReference::kMeanPeak);
  EXPECT_EQ(scenario_preset("paper").noise.snr_reference, SnrReference::kImagePower);
}

}  // namespace
}  // namespace startrail
