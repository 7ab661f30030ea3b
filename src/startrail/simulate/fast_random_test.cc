// Statistical checks of the fast generators against the exact distributions.
#include "startrail/simulate/fast_random.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <vector>

namespace startrail {
namespace {

double normal_cdf(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

TEST(FastRng, SameSeedAndStreamSameSequenceOthersDiffer) {
  FastRng a(42, 7), b(42, 7), c(42, 8), d(43, 7);
  int same_c = 0, same_d = 0;
  for (int i = 0; i < 1000; ++i) {
    const auto va = a.next();
    EXPECT_EQ(va, b.next());
    same_c += va == c.next();
    same_d += va == d.next();
  }
  EXPECT_EQ(same_c, 0);
  EXPECT_EQ(same_d, 0);
}

TEST(FastRng, UniformMomentsAndRange) {
  FastRng r(1, 0);
  const int n = 1 << 20;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    s += u;
    s2 += u * u;
  }
  EXPECT_NEAR(s / n, 0.5, 5 * std::sqrt(1.0 / 12 / n));
  EXPECT_NEAR(s2 / n - std::pow(s / n, 2), 1.0 / 12, 2e-3 / 12 * 10);
}

TEST(FastRng, ZigguratNormalMatchesTheGaussian) {
  FastRng r(3, 1);
  const int n = 2000000;
  double s = 0, s2 = 0, s3 = 0, s4 = 0;
  double beyond3 = 0, beyond4 = 0;
  // Chi-square over 40 bins of width 0.2 on [−4, 4] plus two tails.
  std::vector<double> bins(42, 0.0);
  for (int i = 0; i < n; ++i) {
    const double z = r.normal();
    s += z;
    s2 += z * z;
    s3 += z * z * z;
    s4 += z * z * z * z;
    beyond3 += std::fabs(z) > 3;
    beyond4 += std::fabs(z) > 4;
    const int b = z < -4   ? 0
                  : z >= 4 ? 41
                           : 1 + std::min(39, static_cast<int>(std::floor((z + 4) / 0.2)));
    bins[static_cast<std::size_t>(b)]++;
  }
  const double mean = s / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 5 / std::sqrt(n));
  EXPECT_NEAR(var, 1.0, 5 * std::sqrt(2.0 / n));
  EXPECT_NEAR(s3 / n, 0.0, 5 * std::sqrt(15.0 / n));
  EXPECT_NEAR(s4 / n, 3.0, 5 * std::sqrt(96.0 / n));
  const double p3 = 2 * normal_cdf(-3), p4 = 2 * normal_cdf(-4);
  EXPECT_NEAR(beyond3, n * p3, 5 * std::sqrt(n * p3));
  EXPECT_NEAR(beyond4, n * p4, 5 * std::sqrt(n * p4) + 1);
  double chi2 = 0;
  for (int b = 0; b < 42; ++b) {
    const double lo = -4 + 0.2 * (b - 1), hi = lo + 0.2;
    const double p = b == 0    ? normal_cdf(-4)
                     : b == 41 ? normal_cdf(-4)
                               : normal_cdf(hi) - normal_cdf(lo);
    const double e = n * p;
    chi2 += (bins[static_cast<std::size_t>(b)] - e) * (bins[static_cast<std::size_t>(b)] - e) / e;
  }
  // 41 degrees of freedom: mean 41, sd 9; 99.99 % quantile ≈ 80.
  EXPECT_LT(chi2, 85.0);
}

void check_poisson(double mean, const std::function<std::int64_t()>& draw, int n) {
  std::map<std::int64_t, double> counts;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    const auto k = draw();
    ASSERT_GE(k, 0);
    counts[k]++;
    s += static_cast<double>(k);
    s2 += static_cast<double>(k) * static_cast<double>(k);
  }
  const double m = s / n, v = s2 / n - m * m;
  EXPECT_NEAR(m, mean, 5 * std::sqrt(mean / n) + 1e-12) << "mean " << mean;
  EXPECT_NEAR(v, mean, 6 * mean * std::sqrt(2.0 / n) + 6 * std::sqrt(mean / n)) << "mean " << mean;
  // Chi-square of the pmf over values with expected count ≥ 20, rest pooled.
  double chi2 = 0, pooled_e = 0, pooled_o = 0;
  int dof = 0;
  const auto last = static_cast<std::int64_t>(mean + 10 * std::sqrt(mean) + 10);
  for (std::int64_t k = 0; k <= last; ++k) {
    const double kd = static_cast<double>(k);
    const double e = n * std::exp(-mean + kd * std::log(mean) - std::lgamma(kd + 1));
    const double o = counts.count(k) ? counts[k] : 0.0;
    if (e >= 20) {
      chi2 += (o - e) * (o - e) / e;
      ++dof;
    } else {
      pooled_e += e;
      pooled_o += o;
    }
  }
  if (pooled_e >= 20) {
    chi2 += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
    ++dof;
  }
  EXPECT_LT(chi2, dof + 5 * std::sqrt(2.0 * dof) + 10) << "mean " << mean << " dof " << dof;
}

TEST(FastRng, PoissonIsExactForSmallAndLargeMeans) {
  FastRng r(5, 2);
  for (double mean : {0.05, 0.7, 3.0, 9.99, 10.0, 25.0, 400.0, 1e5})
    check_poisson(
        mean, [&] { return r.poisson(mean); }, 300000);
  EXPECT_EQ(r.poisson(0.0), 0);
  EXPECT_EQ(r.poisson(-1.0), 0);
}

TEST(PoissonTable, MatchesThePoissonDistribution) {
  FastRng r(6, 3);
  for (double mean : {0.0, 0.3, 4.0, 55.0, 2500.0}) {
    PoissonTable t(mean);
    if (mean == 0) {
      for (int i = 0; i < 100; ++i) EXPECT_EQ(t.sample(r), 0);
      continue;
    }
    check_poisson(
        mean, [&] { return t.sample(r); }, 300000);
  }
}

}  // namespace
}  // namespace startrail
