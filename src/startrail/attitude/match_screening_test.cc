#include "startrail/attitude/match_screening.h"

#include <gtest/gtest.h>

#include <random>

#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

// n pairs of a known rotation, sensor directions perturbed by σ_true per axis, stated σ.
std::vector<DirectionPair> noisy_pairs(const Eigen::Quaterniond& q, int n, double sigma_true,
                                       double sigma_stated, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  std::vector<DirectionPair> out;
  for (int i = 0; i < n; ++i) {
    // Within 10° of the boresight.
    const Eigen::Vector3d b = Eigen::Vector3d(0.17 * g(rng), 0.17 * g(rng), 1).normalized();
    DirectionPair p;
    p.inertial = q.conjugate() * b;
    const Eigen::Vector3d e1 = b.unitOrthogonal(), e2 = b.cross(e1);
    p.sensor = (b + sigma_true * (g(rng) * e1 + g(rng) * e2)).normalized();
    p.sigma_rad = sigma_stated;
    out.push_back(p);
  }
  return out;
}

TEST(MatchScreening, RejectsAPlantedOutlierAndKeepsTheOrder) {
  std::mt19937_64 rng(3);
  const Eigen::Quaterniond q = attitude_from_pointing(40, 10, 20);
  const double s = 5e-6;
  std::vector<DirectionPair> pairs = noisy_pairs(q, 30, s, s, rng);
  const Eigen::Vector3d b = pairs[7].sensor;
  pairs[7].sensor = (b + 30 * s * b.unitOrthogonal()).normalized();  // 30 σ off
  const OutlierRejection r = reject_outliers(pairs);
  ASSERT_TRUE(r.estimate.valid);
  EXPECT_EQ(r.count, 1);
  EXPECT_TRUE(r.rejected[7]);
  std::vector<DirectionPair> kept = pairs;
  kept.erase(kept.begin() + 7);
  const AttitudeEstimate direct = quest(kept);
  EXPECT_EQ(r.estimate.q.coeffs(), direct.q.coeffs());  // bit-identical: same pairs, same order
  EXPECT_LT(attitude_error(r.estimate.q, q).total_arcsec, 10 * s * kRadToArcsec);
}

TEST(MatchScreening, NeverBelowTheMinimumAndOffAtZero) {
  std::mt19937_64 rng(4);
  const Eigen::Quaterniond q = attitude_from_pointing(200, -30, 0);
  std::vector<DirectionPair> pairs = noisy_pairs(q, 8, 1e-5, 1e-5, rng);
  std::normal_distribution<double> g(0, 1);
  for (auto& p : pairs)  // every pair far off: 50 σ in a random direction
    p.sensor = (p.sensor + 5e-4 * Eigen::Vector3d(g(rng), g(rng), g(rng))).normalized();
  OutlierRejectionOptions o;
  o.min_keep = 6;
  o.robust_scale = false;
  EXPECT_LE(reject_outliers(pairs, o).count, 2);
  o.k_sigma = 0;
  EXPECT_EQ(reject_outliers(pairs, o).count, 0);
}

// σ stated 3× too small for every pair: the fixed threshold rejects good pairs by the dozen,
// the robust scale none; a 60 σ (true σ) outlier is rejected either way.
TEST(MatchScreening, RobustScaleAbsorbsACommonlyUnderstatedSigma) {
  std::mt19937_64 rng(5);
  const Eigen::Quaterniond q = attitude_from_pointing(10, 60, -45);
  const double s = 1e-5;
  int fixed = 0, robust = 0, planted = 0;
  double scale_sum = 0;
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<DirectionPair> pairs = noisy_pairs(q, 40, s, s / 3, rng);
    const Eigen::Vector3d b = pairs[0].sensor;
    pairs[0].sensor = (b + 60 * s * b.unitOrthogonal()).normalized();
    OutlierRejectionOptions o;
    o.robust_scale = false;
    const OutlierRejection f = reject_outliers(pairs, o);
    fixed += f.count - f.rejected[0];
    o.robust_scale = true;
    const OutlierRejection r = reject_outliers(pairs, o);
    robust += r.count - r.rejected[0];
    planted += r.rejected[0];
    scale_sum += r.scale;
  }
  EXPECT_NEAR(scale_sum / 50, 3.0, 0.15);  // a median of 40: ≈ 11 % scatter per trial
  EXPECT_GT(fixed, 50 * 40 / 20);          // P(Rayleigh > 5/3) = 25 %
  EXPECT_LE(robust, 1);
  EXPECT_EQ(planted, 50);
}

TEST(MatchScreening, CatalogNeighbourWithinTheRadiusOnly) {
  std::vector<CatalogStar> stars(3);
  stars[0].ra_deg = 100, stars[0].dec_deg = 20, stars[0].vmag = 3;
  stars[1].ra_deg = 100, stars[1].dec_deg = 20 + 100 / 3600.0, stars[1].vmag = 6;  // 100″
  stars[2].ra_deg = 130, stars[2].dec_deg = 20, stars[2].vmag = 2;
  const StarCatalog cat = StarCatalog::from_stars(stars);
  std::vector<std::size_t> scratch;
  // The catalog keeps stars brightest first: find them again by magnitude.
  std::uint32_t a = 0, c = 0;
  for (std::uint32_t i = 0; i < cat.size(); ++i) {
    if (cat[i].vmag == 3) a = i;
    if (cat[i].vmag == 2) c = i;
  }
  EXPECT_TRUE(has_catalog_neighbour(cat, a, 101 * kArcsecToRad, scratch));
  EXPECT_FALSE(has_catalog_neighbour(cat, a, 99 * kArcsecToRad, scratch));
  EXPECT_FALSE(has_catalog_neighbour(cat, c, 1 * kDegToRad, scratch));
  EXPECT_FALSE(has_catalog_neighbour(cat, a, 0, scratch));
}

}  // namespace
}  // namespace startrail
