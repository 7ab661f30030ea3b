#include "startrail/attitude/camera_refinement.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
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
  EXPECT_EQ(to_string(parse_camera_parameters("tangential+k3+k2+k1+center+focal")),
            "focal+center+k1+k2+k3+tangential");
  EXPECT_EQ(to_string(parse_camera_parameters("focal+tangential")), "focal+tangential");
  EXPECT_EQ(parse_camera_parameters("focal+tangential").count(), 3);
  EXPECT_THROW(parse_camera_parameters("focal+k3"), Error);  // k3 needs k2
  EXPECT_THROW(parse_camera_parameters("focal+k1+k3"), Error);
  EXPECT_THROW(parse_camera_parameters("focal+p1"), Error);  // p1, p2 go together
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

// A lens with every term: a 60° camera, principal point (+14, −9) px, k1 −0.15, k2 0.05,
// k3 −0.03 (≈ 7 px at the corner) and decentring p1 6·10⁻⁴, p2 −4·10⁻⁴ (≈ 1 px at the
// corner), 300 stars at 0.1 px (k3 is strongly correlated with k1, k2: at 0.3 px its σ is
// 1.1–1.8 px at the corner and the guard keeps it fixed).
CameraModel full_lens(double p1, double p2, double k3) {
  CameraModel c = camera_with(60, 525.5, 502.5, -0.15);
  c.k2 = 0.05;
  c.k3 = k3;
  c.p1 = p1;
  c.p2 = p2;
  return c;
}
Frame lens_frame(const CameraModel& truth, std::uint64_t seed, int n = 300,
                 Eigen::Vector4d region = {0, 0, 1023, 1023}) {
  return make_frame(truth, n, 0.1, seed, region);
}
CameraModel nominal_full(const CameraModel& truth) {
  CameraModel c = nominal_of(truth);
  c.k2 = c.k3 = c.p1 = c.p2 = 0;
  return c;
}
double sd_of(double sum, double sum2, int n) {  // sample SD from Σx, Σx²
  return n > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / n) / (n - 1))) : 0.0;
}
int seeds_or(int n) {  // STARTRAIL_REFINEMENT_SEEDS=200 for the figures in the header
  const char* e = std::getenv("STARTRAIL_REFINEMENT_SEEDS");
  return e ? std::max(1, std::atoi(e)) : n;
}

// p1, p2, k3 recovered within their σ (normalised errors of unit RMS); the attitude better
// than the radial-only fit's, which the unmodelled decentring biases.
TEST(CameraRefinement, RecoversTangentialAndK3WithinTheirSigma) {
  const CameraModel truth = full_lens(6e-4, -4e-4, -0.03);
  CameraRefinementOptions o, radial;
  o.parameters = parse_camera_parameters("focal+center+k1+k2+k3+tangential");
  radial.parameters = parse_camera_parameters("focal+center+k1+k2");
  const int seeds = seeds_or(20);
  double z2[3] = {}, err_full = 0, err_radial = 0, rms_full = 0, rms_radial = 0;
  double err2_full = 0, err2_radial = 0;
  int freed = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    const Frame f = lens_frame(truth, 300 + static_cast<std::uint64_t>(seed));
    const CameraModel start = nominal_full(truth);
    const auto s = refine_camera(f.obs, start, perturbed(f.q_true), o);
    ASSERT_TRUE(s.valid);
    if (!(s.freed == o.parameters)) {
      for (const auto& note : s.notes) std::printf("seed %d: %s\n", seed, note.c_str());
      continue;
    }
    ++freed;
    const double z[3] = {(s.camera.p1 - truth.p1) / s.sigma_p1,
                         (s.camera.p2 - truth.p2) / s.sigma_p2,
                         (s.camera.k3 - truth.k3) / s.sigma_k3};
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(std::abs(z[k]), 4.5) << "seed " << seed << " parameter " << k;
      z2[k] += z[k] * z[k];
    }
    const auto b = refine_camera(f.obs, start, perturbed(f.q_true), radial);
    ASSERT_TRUE(b.valid);
    const double e_full = attitude_error(s.q, f.q_true).total_arcsec;
    const double e_radial = attitude_error(b.q, f.q_true).total_arcsec;
    err_full += e_full, err2_full += e_full * e_full;
    err_radial += e_radial, err2_radial += e_radial * e_radial;
    rms_full += s.rms_after_px;
    rms_radial += b.rms_after_px;
    EXPECT_LT(s.rms_after_px, b.rms_after_px) << "seed " << seed;
  }
  std::printf(
      "freed in %d of %d; normalised error RMS: p1 %.2f, p2 %.2f, k3 %.2f; attitude error "
      "%.1f ± %.1f″ (radial only %.1f ± %.1f″); residual %.3f px (radial only %.3f px)\n",
      freed, seeds, std::sqrt(z2[0] / freed), std::sqrt(z2[1] / freed), std::sqrt(z2[2] / freed),
      err_full / freed, sd_of(err_full, err2_full, freed), err_radial / freed,
      sd_of(err_radial, err2_radial, freed), rms_full / freed, rms_radial / freed);
  ASSERT_GE(freed, seeds * 9 / 10);
  for (int k = 0; k < 3; ++k) {
    const double rms_z = std::sqrt(z2[k] / freed);
    EXPECT_GT(rms_z, 0.5) << "parameter " << k;
    EXPECT_LT(rms_z, 1.6) << "parameter " << k;
  }
  EXPECT_NEAR(rms_full / freed, 0.1 * std::sqrt(2.0), 0.02);
  EXPECT_LT(err_full, 0.2 * err_radial);
}

// An ideal lens (no decentring, k3 = 0) with them requested: the significance test keeps
// them fixed in nearly all seeds (a 3 σ test: ≈ 1 % for the pair, 0.3 % for k3), and the
// attitude is no worse than the radial-only fit's.
TEST(CameraRefinement, IdealLensKeepsTangentialAndK3Fixed) {
  const CameraModel truth = full_lens(0, 0, 0);
  CameraRefinementOptions o, radial;
  o.parameters = parse_camera_parameters("focal+center+k1+k2+k3+tangential");
  radial.parameters = parse_camera_parameters("focal+center+k1+k2");
  const int seeds = seeds_or(40);
  int freed_t = 0, freed_k3 = 0;
  double err_full = 0, err_radial = 0, err2_full = 0, err2_radial = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    const Frame f = lens_frame(truth, 500 + static_cast<std::uint64_t>(seed));
    const CameraModel start = nominal_full(truth);
    const auto s = refine_camera(f.obs, start, perturbed(f.q_true), o);
    const auto b = refine_camera(f.obs, start, perturbed(f.q_true), radial);
    ASSERT_TRUE(s.valid && b.valid);
    ASSERT_TRUE(s.freed.k2 && s.freed.center) << "seed " << seed;  // the truth has them
    freed_t += s.freed.tangential;
    freed_k3 += s.freed.k3;
    const double e_full = attitude_error(s.q, f.q_true).total_arcsec;
    const double e_radial = attitude_error(b.q, f.q_true).total_arcsec;
    err_full += e_full, err2_full += e_full * e_full;
    err_radial += e_radial, err2_radial += e_radial * e_radial;
  }
  std::printf(
      "%d seeds: tangential freed in %d, k3 in %d; attitude error %.2f ± %.2f″ (radial only "
      "%.2f ± %.2f″)\n",
      seeds, freed_t, freed_k3, err_full / seeds, sd_of(err_full, err2_full, seeds),
      err_radial / seeds, sd_of(err_radial, err2_radial, seeds));
  EXPECT_LE(freed_t, std::max(2, seeds / 20));
  EXPECT_LE(freed_k3, std::max(2, seeds / 20));
  EXPECT_LE(err_full, 1.1 * err_radial);
}

TEST(CameraRefinement, RefusesTangentialAndK3WithoutTheStars) {
  const CameraModel truth = full_lens(6e-4, -4e-4, -0.03);
  CameraRefinementOptions o;
  o.parameters = parse_camera_parameters("focal+center+k1+k2+k3+tangential");
  auto has_note = [](const CameraRefinementSummary& s, const std::string& what) {
    for (const auto& note : s.notes)
      if (note.find(what) != std::string::npos) return true;
    return false;
  };
  {  // 15 stars: fewer than either needs (20, 60).
    const Frame f = lens_frame(truth, 11, 15);
    const auto s = refine_camera(f.obs, nominal_full(truth), perturbed(f.q_true), o);
    ASSERT_TRUE(s.valid);
    EXPECT_FALSE(s.freed.tangential || s.freed.k3 || s.freed.k2);
    EXPECT_TRUE(has_note(s, "tangential distortion fixed: 15 stars"));
    EXPECT_TRUE(has_note(s, "k3 fixed: 15 stars"));
    EXPECT_TRUE(std::isnan(s.sigma_p1) && std::isnan(s.sigma_p2) && std::isnan(s.sigma_k3));
  }
  {  // 300 stars on the left third only: the outer stars lie in 2 of 4 quadrants.
    const Frame f = lens_frame(truth, 12, 300, {0, 0, 340, 1023});
    const auto s = refine_camera(f.obs, nominal_full(truth), perturbed(f.q_true), o);
    ASSERT_TRUE(s.valid);
    EXPECT_FALSE(s.freed.tangential);
    EXPECT_FALSE(s.freed.center);
    EXPECT_TRUE(has_note(s, "in 2 of 4 quadrants"));
  }
  {  // 300 stars in the central quarter: nothing beyond the focal length.
    const Frame f = lens_frame(truth, 13, 300, {380, 380, 640, 640});
    const auto s = refine_camera(f.obs, nominal_full(truth), perturbed(f.q_true), o);
    ASSERT_TRUE(s.valid);
    EXPECT_EQ(to_string(s.freed), "focal");
    EXPECT_TRUE(has_note(s, "tangential distortion fixed"));
  }
  {  // 25 stars at 1 px: counts and spread suffice, but σ(p1, p2) is several px at the corner.
    const Frame f = make_frame(truth, 25, 1.0, 14);
    CameraRefinementOptions ot;
    ot.parameters = parse_camera_parameters("focal+k1+tangential");
    const auto s = refine_camera(f.obs, nominal_full(truth), perturbed(f.q_true), ot);
    ASSERT_TRUE(s.valid);
    EXPECT_FALSE(s.freed.tangential);
    EXPECT_TRUE(has_note(s, "px at the corner >"));
  }
}

// The real images' geometry (attitude/README.md): 11.4° across 1024 × 768, k1 0.1, the
// principal point (+8, +10) px off, no decentring; 120 stars at 0.1 px (with 64 at 0.16 px
// σ(cx, cy) is 5–6 px even alone and the guard keeps the centre fixed). The decentring
// pattern and a principal-point shift are strongly correlated there: asked for both, the
// decentring is dropped (not significant, or correlated with the principal point when that
// fails) and the principal point kept.
TEST(CameraRefinement, NarrowFieldPrefersThePrincipalPointOverDecentring) {
  CameraModel truth;
  truth.width = 1024;
  truth.height = 768;
  truth.pixel_pitch_mm = 0.01;
  truth.focal_length_mm = 512.0 / std::tan(5.7 * kDegToRad) * truth.pixel_pitch_mm;
  truth.cx = 519.5;
  truth.cy = 393.5;
  truth.k1 = 0.1;
  CameraRefinementOptions o;
  o.parameters = parse_camera_parameters("focal+center+k1+tangential");
  const int seeds = 20;
  int center_kept = 0, correlated_note = 0;
  for (int seed = 0; seed < seeds; ++seed) {
    const Frame f =
        make_frame(truth, 120, 0.1, 700 + static_cast<std::uint64_t>(seed), {0, 0, 1023, 767});
    const auto s = refine_camera(f.obs, nominal_of(truth), perturbed(f.q_true), o);
    ASSERT_TRUE(s.valid);
    EXPECT_FALSE(s.freed.tangential) << "seed " << seed;
    center_kept += to_string(s.freed) == "focal+center+k1";
    for (const auto& note : s.notes)
      correlated_note += note.find("tangential distortion fixed: correlated") == 0;
  }
  std::printf("%d seeds: focal+center+k1 freed in %d, decentring dropped as correlated in %d\n",
              seeds, center_kept, correlated_note);
  EXPECT_GE(center_kept, seeds * 3 / 4);
}

// Held-out check: on a distorted, off-centre lens the refined camera predicts held-out stars
// better than the focal-only one (to ≈ the noise, σ√2 per star); on an ideal lens asking for
// more parameters predicts no worse; the same seed gives the same figures.
TEST(CameraRefinement, HoldoutPredictsHeldOutStars) {
  CameraRefinementOptions focal, joint, all;
  joint.parameters = parse_camera_parameters("focal+center+k1");
  all.parameters = parse_camera_parameters("focal+center+k1+k2+k3+tangential");
  {
    const CameraModel truth = camera_with(40, 525.5, 502.5, -0.08);
    const Frame f = make_frame(truth, 150, 0.3, 21);
    const auto a =
        holdout_camera_refinement(f.obs, nominal_of(truth), perturbed(f.q_true), focal, 4);
    const auto b =
        holdout_camera_refinement(f.obs, nominal_of(truth), perturbed(f.q_true), joint, 4);
    EXPECT_EQ(b.repeats, 4);
    EXPECT_EQ(b.fits, 8);
    EXPECT_EQ(b.predictions, 4 * 150);
    ASSERT_FALSE(b.freed.empty());
    EXPECT_EQ(b.freed[0].first, "focal+center+k1");
    EXPECT_GT(a.rms_px, 3 * b.rms_px);
    EXPECT_NEAR(b.rms_px, 0.3 * std::sqrt(2.0), 0.06);
    const auto again =
        holdout_camera_refinement(f.obs, nominal_of(truth), perturbed(f.q_true), joint, 4);
    EXPECT_EQ(again.rms_px, b.rms_px);
  }
  {
    const CameraModel ideal = camera_with(40, 511.5, 511.5, 0);
    const Frame f = make_frame(ideal, 150, 0.3, 22);
    const auto a =
        holdout_camera_refinement(f.obs, nominal_of(ideal), perturbed(f.q_true), focal, 4);
    const auto c = holdout_camera_refinement(f.obs, nominal_of(ideal), perturbed(f.q_true), all, 4);
    EXPECT_LT(c.rms_px, 1.05 * a.rms_px);
  }
  {  // More groups than stars: nothing done.
    const CameraModel truth = camera_with(40, 511.5, 511.5, 0);
    const Frame f = make_frame(truth, 5, 0.3, 23);
    const auto h = holdout_camera_refinement(f.obs, truth, f.q_true, focal, 2, 6);
    EXPECT_EQ(h.fits, 0);
    EXPECT_TRUE(std::isnan(h.rms_px));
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
