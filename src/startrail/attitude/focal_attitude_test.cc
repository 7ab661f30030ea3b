#include "startrail/attitude/focal_attitude.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

struct FocalFrame {
  Eigen::Quaterniond q;
  std::vector<Eigen::Vector2d> px;  // measured pixels
  std::vector<Eigen::Vector3d> inertial;
  std::vector<double> sigma_px;
};

// n stars uniform over the image of `truth`, measured with Gaussian noise σ_px (star 0 with
// bright_sigma_px when > 0: the lopsided case), at a random attitude.
FocalFrame make_focal_frame(const CameraModel& truth, int n, double sigma_px,
                            double bright_sigma_px, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  FocalFrame f;
  f.q = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
  while (static_cast<int>(f.px.size()) < n) {
    Eigen::Vector2d p(u(rng) * (truth.width - 1), u(rng) * (truth.height - 1));
    const double s = f.px.empty() && bright_sigma_px > 0 ? bright_sigma_px : sigma_px;
    if (f.px.empty() && bright_sigma_px > 0) p = {truth.width - 20.0, 20.0};  // a corner
    f.inertial.push_back(f.q.conjugate() * truth.pixel_to_direction(p));
    f.px.push_back(p + s * Eigen::Vector2d(g(rng), g(rng)));
    f.sigma_px.push_back(s);
  }
  return f;
}

std::vector<DirectionPair> pairs_at(const FocalFrame& f, const CameraModel& cam) {
  std::vector<DirectionPair> pairs;
  for (std::size_t i = 0; i < f.px.size(); ++i)
    pairs.push_back(
        {cam.pixel_to_direction(f.px[i]), f.inertial[i], f.sigma_px[i] / cam.focal_px()});
  return pairs;
}

// From a focal length 0.8 px off, two Gauss–Newton steps (re-measuring the directions at
// each new focal length, QUEST in between) reach the joint minimum; over many frames the
// focal length's error matches its σ and the attitude's error the marginal covariance
// (measured / predicted within 15 %), while QUEST's conditional covariance is too small in
// the lopsided case. With and without radial distortion (the D⁻¹ path).
TEST(FocalAttitude, JointStepIsUnbiasedAndTheMarginalCovarianceMatchesTheError) {
  for (const double k1 : {0.0, -0.1}) {
    for (const double bright : {0.0, 0.003}) {
      CameraModel truth;  // 20.1° paper camera
      truth.k1 = k1;
      std::mt19937_64 rng(5);
      double ef2 = 0, pf2 = 0, ec2 = 0, pc2 = 0, qc2 = 0, er2 = 0, pr2 = 0;
      const int trials = 400;
      for (int t = 0; t < trials; ++t) {
        const FocalFrame f = make_focal_frame(truth, 25, 0.3, bright, rng);
        CameraModel cam = truth;
        cam.focal_length_mm = (truth.focal_px() + 0.8) * truth.pixel_pitch_mm;
        AttitudeEstimate est;
        FocalAttitudeStep step;
        for (int it = 0; it < 3; ++it) {
          const auto pairs = pairs_at(f, cam);
          est = quest(pairs);
          ASSERT_TRUE(est.valid);
          step = focal_attitude_step(pairs, est.q, cam);
          ASSERT_TRUE(step.valid);
          if (it < 2)
            cam.focal_length_mm = (cam.focal_px() + step.delta_focal_px) * cam.pixel_pitch_mm;
        }
        ASSERT_LT(std::abs(step.delta_focal_px), 1e-3 * step.sigma_focal_px) << "not converged";
        const double ef = cam.focal_px() - truth.focal_px();
        ef2 += ef * ef;
        pf2 += step.sigma_focal_px * step.sigma_focal_px;
        const AttitudeError e = attitude_error(est.q, f.q);
        ec2 += e.cross_boresight_arcsec * e.cross_boresight_arcsec;
        er2 += e.roll_arcsec * e.roll_arcsec;
        const Eigen::Matrix3d& P = step.covariance_rad2;
        pc2 += (P(0, 0) + P(1, 1)) * kRadToArcsec * kRadToArcsec;
        pr2 += P(2, 2) * kRadToArcsec * kRadToArcsec;
        qc2 += std::pow(est.sigma_cross_arcsec(), 2);
      }
      const double rf = std::sqrt(ef2 / pf2), rc = std::sqrt(ec2 / pc2), rr = std::sqrt(er2 / pr2),
                   rq = std::sqrt(ec2 / qc2);
      SCOPED_TRACE(::testing::Message()
                   << "k1 " << k1 << ", bright σ " << bright << ": focal " << rf << ", cross " << rc
                   << ", roll " << rr << ", cross vs QUEST's conditional σ " << rq);
      // 400 frames: relative σ of these RMS ratios ≈ 2.5–3.5 %.
      EXPECT_NEAR(rf, 1.0, 0.15);
      EXPECT_NEAR(rc, 1.0, 0.15);
      EXPECT_NEAR(rr, 1.0, 0.15);
      if (bright > 0) {
        EXPECT_GT(rq, 1.2);  // conditional on f: too small here (1.35)
      }
    }
  }
}

TEST(FocalAttitude, TooFewPairsIsInvalid) {
  CameraModel cam;
  std::vector<DirectionPair> pairs(2);
  pairs[0].sensor = pairs[0].inertial = Eigen::Vector3d(0.01, 0, 1).normalized();
  pairs[1].sensor = pairs[1].inertial = Eigen::Vector3d(0, 0.01, 1).normalized();
  EXPECT_FALSE(focal_attitude_step(pairs, Eigen::Quaterniond::Identity(), cam).valid);
}

}  // namespace
}  // namespace startrail
