#include "startrail/attitude/camera_refinement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

// A 1024² camera with the given horizontal field (degrees), principal point and k1.
CameraModel camera_with(double fov_deg, double cx, double cy, double k1) {
  CameraModel c;
  c.pixel_pitch_mm = 0.01;
  c.focal_length_mm = 512.0 / std::tan(fov_deg * kDegToRad / 2) * c.pixel_pitch_mm;
  c.cx = cx;
  c.cy = cy;
  c.k1 = k1;
  return c;
}

struct Frame {
  std::vector<CameraObservation> obs;
  Eigen::Quaterniond q_true;
};

// n stars at uniform random pixels of `region` (x0, y0, x1, y1) seen by the true camera at a
// random attitude: their inertial directions from the true camera, the measured pixels with
// Gaussian noise σ (px) and `outliers` points displaced by 40 px.
Frame make_frame(const CameraModel& truth, int n, double sigma, std::uint64_t seed,
                 Eigen::Vector4d region = {0, 0, 1023, 1023}, int outliers = 0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> ux(region[0], region[2]), uy(region[1], region[3]);
  Frame f;
  f.q_true = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d px(ux(rng), uy(rng));
    CameraObservation o;
    o.inertial = f.q_true.conjugate() * truth.pixel_to_direction(px);
    o.pixel = px + sigma * Eigen::Vector2d(g(rng), g(rng));
    if (i < outliers) o.pixel += Eigen::Vector2d(40, -30);
    o.sigma_px = sigma;
    f.obs.push_back(o);
  }
  return f;
}

// The nominal camera a solver starts from: image-centre principal point, no distortion,
// focal length off by 0.5 %, attitude off by a few arcminutes.
CameraModel nominal_of(const CameraModel& truth) {
  CameraModel c = truth;
  c.cx = c.cy = std::numeric_limits<double>::quiet_NaN();
  c.k1 = 0;
  c.focal_length_mm *= 1.005;
  return c;
}
Eigen::Quaterniond perturbed(const Eigen::Quaterniond& q) {
  return quaternion_from_rotation_vector(Eigen::Vector3d(1e-3, -7e-4, 2e-3)) * q;
}

TEST(CameraRefinement, DistortionJacobianMatchesFiniteDifferences) {
  CameraModel c;
  c.k1 = -0.12, c.k2 = 0.05, c.k3 = 0.01, c.p1 = 1e-3, c.p2 = -2e-3;
  for (const Eigen::Vector2d& uv : {Eigen::Vector2d(0.1, -0.2), Eigen::Vector2d(-0.3, 0.05)}) {
    const Eigen::Matrix2d J = distortion_jacobian(c, uv);
    const double h = 1e-6;
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d e = Eigen::Vector2d::Zero();
      e[k] = h;
      const Eigen::Vector2d num = (c.distort(uv + e) - c.distort(uv - e)) / (2 * h);
      EXPECT_NEAR((J.col(k) - num).norm(), 0, 1e-8);
    }
  }
}

TEST(CameraRefinement, ParsesParameterSets) {
  EXPECT_EQ(to_string(parse_camera_parameters("none")), "none");
  EXPECT_EQ(to_string(parse_camera_parameters("focal")), "focal");
  EXPECT_EQ(to_string(parse_camera_parameters("k1+focal+center")), "focal+center+k1");
  EXPECT_EQ(to_string(parse_camera_parameters("focal+center+k1+k2")), "focal+center+k1+k2");
  EXPECT_THROW(parse_camera_parameters("focal+k3"), Error);
  EXPECT_THROW(parse_camera_parameters("focal+k2"), Error);
  EXPECT_THROW(parse_camera_parameters(""), Error);
}

// Known truth: a 40° camera with the principal point 14 px / −9 px off the centre and
// barrel distortion k1 = −0.08 (≈ 20 px at the corner), 150 stars, 0.3 px noise, 20 seeds
// (a 30° field at 0.5 px leaves σ(cx) ≈ 1.8 px, which the default guard refuses).
// The refined parameters must lie within their stated σ (normalised errors of unit RMS),
// and the attitude must be better than the focal-only fit's.
TEST(CameraRefinement, RecoversFocalCenterK1WithinTheirSigma) {
  const CameraModel truth = camera_with(40, 525.5, 502.5, -0.08);
  CameraRefinementOptions o;
  o.parameters = parse_camera_parameters("focal+center+k1");
  CameraRefinementOptions focal_only;
  const double sigma_px = 0.3;
  double z2[4] = {}, err_joint = 0, err_focal = 0;
  const int seeds = 20;
  for (int seed = 0; seed < seeds; ++seed) {
    const Frame f = make_frame(truth, 150, sigma_px, 100 + seed);
    const CameraModel start = nominal_of(truth);
    const auto s = refine_camera(f.obs, start, perturbed(f.q_true), o);
    ASSERT_TRUE(s.valid);
    ASSERT_EQ(to_string(s.freed), "focal+center+k1") << (s.notes.empty() ? "" : s.notes[0]);
    const double z[4] = {(s.camera.focal_px() - truth.focal_px()) / s.sigma_focal_px,
                         (s.camera.cx - truth.cx) / s.sigma_cx_px,
                         (s.camera.cy - truth.cy) / s.sigma_cy_px,
                         (s.camera.k1 - truth.k1) / s.sigma_k1};
    for (int k = 0; k < 4; ++k) {
      EXPECT_LT(std::abs(z[k]), 4.0) << "seed " << seed << " parameter " << k;
      z2[k] += z[k] * z[k];
    }
    EXPECT_LT(s.rms_after_px, s.rms_before_px);
    EXPECT_NEAR(s.rms_after_px, sigma_px * std::sqrt(2.0), 0.1);
    EXPECT_GT(s.center_attitude_correlation, 0.5);  // the correlation the header describes
    const auto b = refine_camera(f.obs, start, perturbed(f.q_true), focal_only);
    ASSERT_EQ(to_string(b.freed), "focal");
    err_joint += attitude_error(s.q, f.q_true).total_arcsec;
    err_focal += attitude_error(b.q, f.q_true).total_arcsec;
  }
  std::printf(
      "normalised error RMS: focal %.2f, cx %.2f, cy %.2f, k1 %.2f; mean attitude error "
      "joint %.1f″, focal-only %.1f″\n",
      std::sqrt(z2[0] / seeds), std::sqrt(z2[1] / seeds), std::sqrt(z2[2] / seeds),
      std::sqrt(z2[3] / seeds), err_joint / seeds, err_focal / seeds);
  for (int k = 0; k < 4; ++k) {
    const double rms_z = std::sqrt(z2[k] / seeds);
    EXPECT_GT(rms_z, 0.5) << "parameter " << k;
    EXPECT_LT(rms_z, 1.6) << "parameter " << k;
  }
  // Focal-only: the offset principal point biases the attitude by ≈ 17 px × 148″/px.
  EXPECT_LT(err_joint / seeds, 0.3 * err_focal / seeds)
      << "joint " << err_joint / seeds << "″, focal-only " << err_focal / seeds << "″";
}

TEST(CameraRefinement, RobustToAMisidentifiedStar) {
  const CameraModel truth = camera_with(40, 525.5, 502.5, -0.08);
  const Frame f = make_frame(truth, 150, 0.3, 7, {0, 0, 1023, 1023}, 2);
  CameraRefinementOptions o;
  o.parameters = parse_camera_parameters("focal+center+k1");
  const auto s = refine_camera(f.obs, nominal_of(truth), perturbed(f.q_true), o);
  ASSERT_TRUE(s.valid);
  ASSERT_TRUE(s.freed.center && s.freed.k1) << (s.notes.empty() ? "" : s.notes[0]);
  EXPECT_GE(s.downweighted, 2);
  EXPECT_LT(std::abs(s.camera.k1 - truth.k1), 4 * s.sigma_k1);
  EXPECT_LT(std::abs(s.camera.cx - truth.cx), 4 * s.sigma_cx_px);
}

TEST(CameraRefinement, RefusesParametersTheStarsCannotSupport) {
  const CameraModel truth = camera_with(20, 511.5, 511.5, -0.05);
  CameraRefinementOptions o;
  o.parameters = parse_camera_parameters("focal+center+k1+k2");
  {  // Too few stars: only the focal length.
    const Frame f = make_frame(truth, 10, 0.5, 3);
    const auto s = refine_camera(f.obs, nominal_of(truth), perturbed(f.q_true), o);
    ASSERT_TRUE(s.valid);
    EXPECT_EQ(to_string(s.freed), "focal");
    EXPECT_GE(s.notes.size(), 2u);
  }
  {  // Many stars clustered near the centre: no distortion, no principal point.
    const Frame f = make_frame(truth, 80, 0.5, 4, {380, 380, 640, 640});
    const auto s = refine_camera(f.obs, nominal_of(truth), perturbed(f.q_true), o);
    ASSERT_TRUE(s.valid);
    EXPECT_EQ(to_string(s.freed), "focal");
    EXPECT_TRUE(std::isnan(s.sigma_cx_px));
    EXPECT_TRUE(std::isnan(s.sigma_k1));
  }
  {  // A narrow 5° field, stars everywhere: the principal point is ≈ the attitude (σ large).
    const CameraModel narrow = camera_with(5, 511.5, 511.5, 0);
    const Frame f = make_frame(narrow, 60, 0.5, 5);
    CameraRefinementOptions oc;
    oc.parameters = parse_camera_parameters("focal+center");
    const auto s = refine_camera(f.obs, nominal_of(narrow), perturbed(f.q_true), oc);
    ASSERT_TRUE(s.valid);
    EXPECT_FALSE(s.freed.center);
    ASSERT_FALSE(s.notes.empty());
    EXPECT_NE(s.notes.back().find("principal point fixed"), std::string::npos) << s.notes.back();
    EXPECT_LT(attitude_error(s.q, f.q_true).cross_boresight_arcsec, 5);
  }
}

TEST(CameraRefinement, RefusesAnUnphysicalResult) {
  // Real distortion of ≈ 7 % at the corner against a bound of 1 %: k1 is dropped with a note,
  // the focal-only fit returned.
  const CameraModel truth = camera_with(40, 511.5, 511.5, -0.25);
  const Frame f = make_frame(truth, 150, 0.3, 8);
  CameraRefinementOptions o;
  o.parameters = parse_camera_parameters("focal+k1");
  o.max_distortion_fraction = 0.01;
  const auto s = refine_camera(f.obs, nominal_of(truth), perturbed(f.q_true), o);
  ASSERT_TRUE(s.valid);
  EXPECT_EQ(to_string(s.freed), "focal");
  ASSERT_FALSE(s.notes.empty());
  EXPECT_NE(s.notes.back().find("not physical"), std::string::npos) << s.notes.back();
  EXPECT_EQ(s.camera.k1, 0);
}

}  // namespace
}  // namespace startrail
