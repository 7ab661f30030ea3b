#include "startrail/attitude/estimation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

// Unit vectors spread over a cone of half-angle `radius_rad` about +z (sensor frame).
std::vector<Eigen::Vector3d> field_directions(int n, double radius_rad, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Vector3d> out;
  while (static_cast<int>(out.size()) < n) {
    double x = u(rng), y = u(rng);
    if (x * x + y * y > 1) continue;
    out.push_back(
        Eigen::Vector3d(x * std::tan(radius_rad), y * std::tan(radius_rad), 1).normalized());
  }
  return out;
}

// Perturbs a unit vector by an isotropic Gaussian angle of σ per axis.
Eigen::Vector3d perturb(const Eigen::Vector3d& v, double sigma, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, sigma);
  Eigen::Vector3d a = v.unitOrthogonal(), b = v.cross(a);
  return (v + g(rng) * a + g(rng) * b).normalized();
}

Eigen::Quaterniond random_attitude(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;
  return q;
}

std::vector<DirectionPair> make_pairs(const Eigen::Quaterniond& q_true, int n, double noise,
                                      std::mt19937_64& rng) {
  std::vector<DirectionPair> pairs;
  for (const auto& b : field_directions(n, 10 * kDegToRad, rng)) {
    DirectionPair p;
    p.inertial = q_true.conjugate() * b;
    p.sensor = noise > 0 ? perturb(b, noise, rng) : b;
    p.sigma_rad = noise > 0 ? noise : 1e-5;
    pairs.push_back(p);
  }
  return pairs;
}

TEST(Estimation, TriadRecoversExactRotation) {
  std::mt19937_64 rng(1);
  for (int t = 0; t < 50; ++t) {
    Eigen::Quaterniond q = random_attitude(rng);
    auto pairs = make_pairs(q, 2, 0, rng);
    AttitudeEstimate e = triad(pairs[0], pairs[1]);
    ASSERT_TRUE(e.valid);
    EXPECT_LT(attitude_error(e.q, q).total_arcsec, 1e-6);
    // Applying q maps inertial to sensor (DESIGN.md convention).
    EXPECT_LT((e.q * pairs[1].inertial - pairs[1].sensor).norm(), 1e-12);
  }
}

TEST(Estimation, TriadRejectsParallelVectors) {
  DirectionPair a{Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), 1e-4};
  EXPECT_FALSE(triad(a, a).valid);
}

TEST(Estimation, QuestAndDavenportAgreeWithTruthAndEachOther) {
  std::mt19937_64 rng(2);
  for (int t = 0; t < 200; ++t) {
    Eigen::Quaterniond q = random_attitude(rng);
    auto exact = make_pairs(q, 6, 0, rng);
    EXPECT_LT(attitude_error(quest(exact).q, q).total_arcsec, 1e-5);
    EXPECT_LT(attitude_error(davenport_q(exact).q, q).total_arcsec, 1e-5);
    auto noisy = make_pairs(q, 6, 20 * kArcsecToRad, rng);
    AttitudeEstimate a = quest(noisy), b = davenport_q(noisy);
    ASSERT_TRUE(a.valid && b.valid);
    // Both minimise the same loss: the same optimum to far below the noise.
    EXPECT_LT(attitude_error(a.q, b.q).total_arcsec, 1e-4);
    EXPECT_NEAR(a.loss, b.loss, 1e-6 * (1 + b.loss));
  }
}

TEST(Estimation, QuestHandlesRotationsNear180Degrees) {
  std::mt19937_64 rng(3);
  const std::vector<Eigen::Vector3d> axes = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                             Eigen::Vector3d(1, 2, 3).normalized()};
  for (const Eigen::Vector3d& axis : axes) {
    Eigen::Quaterniond q(Eigen::AngleAxisd(kPi - 1e-9, axis));
    auto pairs = make_pairs(q, 5, 0, rng);
    EXPECT_LT(attitude_error(quest(pairs).q, q).total_arcsec, 1e-4);
  }
}

TEST(Estimation, WeightsFollowSigma) {
  // One bad vector with a large σ barely moves the answer; with a small σ it would.
  std::mt19937_64 rng(4);
  Eigen::Quaterniond q = random_attitude(rng);
  auto pairs = make_pairs(q, 8, 0, rng);
  for (auto& p : pairs) p.sigma_rad = 5 * kArcsecToRad;
  pairs[0].sensor = perturb(pairs[0].sensor, 300 * kArcsecToRad, rng);
  pairs[0].sigma_rad = 1e4 * kArcsecToRad;
  EXPECT_LT(attitude_error(quest(pairs).q, q).total_arcsec, 0.1);
  pairs[0].sigma_rad = 5 * kArcsecToRad;
  EXPECT_GT(attitude_error(quest(pairs).q, q).total_arcsec, 5);
}

// The covariance predicts the actual error: over many noisy trials with per-star σ varying
// by 4×, the measured RMS cross-boresight and roll errors agree with √mean(P) within 20 %,
// and the mean Mahalanobis distance δθᵀ P⁻¹ δθ is ≈ 3 (three degrees of freedom).
TEST(Estimation, CovarianceMatchesMonteCarloError) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> sig(5, 20);  // arcsec
  const int trials = 3000;
  double cross2 = 0, roll2 = 0, pcross = 0, proll = 0, mahal = 0;
  for (int t = 0; t < trials; ++t) {
    Eigen::Quaterniond q = random_attitude(rng);
    std::vector<DirectionPair> pairs;
    for (const auto& b : field_directions(10, 10 * kDegToRad, rng)) {
      DirectionPair p;
      p.sigma_rad = sig(rng) * kArcsecToRad;
      p.inertial = q.conjugate() * b;
      p.sensor = perturb(b, p.sigma_rad, rng);
      pairs.push_back(p);
    }
    AttitudeEstimate e = quest(pairs);
    ASSERT_TRUE(e.valid);
    AttitudeError err = attitude_error(e.q, q);
    cross2 += err.cross_boresight_arcsec * err.cross_boresight_arcsec;
    roll2 += err.roll_arcsec * err.roll_arcsec;
    pcross += e.sigma_cross_arcsec() * e.sigma_cross_arcsec();
    proll += e.sigma_roll_arcsec() * e.sigma_roll_arcsec();
    Eigen::Vector3d d = rotation_vector_from_quaternion(e.q * q.conjugate());
    mahal += d.dot(e.covariance_rad2.inverse() * d);
  }
  const double cross_ratio = std::sqrt(cross2 / pcross), roll_ratio = std::sqrt(roll2 / proll);
  EXPECT_NEAR(cross_ratio, 1.0, 0.2) << "measured / predicted RMS cross-boresight";
  EXPECT_NEAR(roll_ratio, 1.0, 0.2) << "measured / predicted RMS roll";
  EXPECT_NEAR(mahal / trials, 3.0, 0.3);
  // A 10-star, 20° field: roll is far weaker than cross-boresight (lever arm ≈ field radius).
  EXPECT_GT(proll, 10 * pcross);
}

// The a-posteriori covariance follows the residuals: with the σ right, χ²/ν averages 1 and
// the posterior σ is the prior's; with every σ reported half the real noise, the prior
// predicts half the error and the posterior still the right one (within 20 %).
TEST(Estimation, PosteriorCovarianceFollowsTheResiduals) {
  for (const double real_over_reported : {1.0, 2.0}) {
    std::mt19937_64 rng(6);
    std::uniform_real_distribution<double> sig(5, 20);  // arcsec
    const int trials = 2000;
    double cross2 = 0, roll2 = 0, prior_c = 0, prior_r = 0, post_c = 0, post_r = 0, chi2 = 0;
    for (int t = 0; t < trials; ++t) {
      Eigen::Quaterniond q = random_attitude(rng);
      std::vector<DirectionPair> pairs;
      for (const auto& b : field_directions(12, 10 * kDegToRad, rng)) {
        DirectionPair p;
        p.sigma_rad = sig(rng) * kArcsecToRad;
        p.inertial = q.conjugate() * b;
        p.sensor = perturb(b, real_over_reported * p.sigma_rad, rng);
        pairs.push_back(p);
      }
      const AttitudeEstimate e = quest(pairs);
      ASSERT_TRUE(e.valid);
      ASSERT_EQ(e.pairs, 12);
      const AttitudeError err = attitude_error(e.q, q);
      cross2 += err.cross_boresight_arcsec * err.cross_boresight_arcsec;
      roll2 += err.roll_arcsec * err.roll_arcsec;
      prior_c += std::pow(e.sigma_cross_arcsec(), 2);
      prior_r += std::pow(e.sigma_roll_arcsec(), 2);
      post_c += std::pow(e.sigma_cross_posterior_arcsec(), 2);
      post_r += std::pow(e.sigma_roll_posterior_arcsec(), 2);
      chi2 += e.reduced_chi2();
      EXPECT_NEAR(e.covariance_posterior_rad2()(2, 2), e.covariance_rad2(2, 2) * e.reduced_chi2(),
                  1e-30);
    }
    const double k = real_over_reported;
    EXPECT_NEAR(chi2 / trials, k * k, 0.05 * k * k);
    EXPECT_NEAR(std::sqrt(cross2 / prior_c), k, 0.2 * k);
    EXPECT_NEAR(std::sqrt(roll2 / prior_r), k, 0.2 * k);
    EXPECT_NEAR(std::sqrt(cross2 / post_c), 1.0, 0.2);
    EXPECT_NEAR(std::sqrt(roll2 / post_r), 1.0, 0.2);
  }
  // Two exact pairs: ν = 1, χ² ≈ 0; no pairs: undefined.
  std::mt19937_64 rng(7);
  const Eigen::Quaterniond q = random_attitude(rng);
  const AttitudeEstimate two = quest(make_pairs(q, 2, 0, rng));
  ASSERT_TRUE(two.valid);
  EXPECT_EQ(two.pairs, 2);
  EXPECT_LT(two.reduced_chi2(), 1e-6);
  EXPECT_TRUE(std::isnan(AttitudeEstimate{}.reduced_chi2()));
}

}  // namespace
}  // namespace startrail
