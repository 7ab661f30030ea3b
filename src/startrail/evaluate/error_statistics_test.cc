// The paper's own numbers as test vectors (Sensors 2018, 18, 4259; METHOD.md).
#include "startrail/evaluate/error_statistics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "startrail/core/error.h"

namespace startrail {
namespace {

// Table 1: real (x0, y0), before (x1, y1), after (x2, y2), px.
constexpr double kTable1[6][6] = {
    {769.5230, 51.6882, 769.4922, 51.6136, 769.9165, 51.7856},
    {428.8964, 129.9844, 429.6600, 128.5301, 428.4559, 129.7142},
    {756.1361, 143.6791, 756.4673, 143.0625, 755.8765, 143.6954},
    {324.2521, 178.2613, 325.0366, 178.8114, 323.7439, 178.6738},
    {506.1756, 180.5237, 507.7108, 180.8036, 505.8419, 180.8086},
    {344.5397, 167.9456, 342.6581, 168.2032, 343.6593, 168.0500},
};

std::vector<double> column(int c) {
  std::vector<double> v;
  for (const auto& row : kTable1) v.push_back(row[c]);
  return v;
}

TEST(ErrorStatistics, Table1RowsGiveTable2Distances) {
  const auto before = error_distances(column(2), column(3), column(0), column(1));
  const auto after = error_distances(column(4), column(5), column(0), column(1));
  const double table2_before[6] = {0.0808, 1.6426, 0.6999, 0.9581, 1.5605, 1.8992};
  const double table2_after[6] = {0.4054, 0.5166, 0.2601, 0.6546, 0.4388, 0.8866};
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(before[static_cast<std::size_t>(i)], table2_before[i], 1e-4) << i;
    EXPECT_NEAR(after[static_cast<std::size_t>(i)], table2_after[i], 2e-4) << i;
  }
  // One star got worse: 0.081 -> 0.405 px.
  EXPECT_GT(after[0], before[0]);
}

TEST(ErrorStatistics, Table2MetricIsTheSampleVarianceOfTheDistances) {
  const auto before = error_statistics(error_distances(column(2), column(3), column(0), column(1)));
  const auto after = error_statistics(error_distances(column(4), column(5), column(0), column(1)));
  // The paper's "mean square error of the errors".
  EXPECT_NEAR(before.sample_variance, 0.4709, 5e-5);
  EXPECT_NEAR(after.sample_variance, 0.0479, 5e-5);
  EXPECT_NEAR(relative_reduction(before.sample_variance, after.sample_variance), 0.898, 5e-4);
  // The plain statistics of the same six stars (METHOD.md).
  EXPECT_NEAR(before.rms, 1.301, 5e-4);
  EXPECT_NEAR(after.rms, 0.564, 5e-4);
  EXPECT_NEAR(relative_reduction(before.rms, after.rms), 0.567, 5e-4);
  EXPECT_NEAR(before.mean, 1.140, 5e-4);
  EXPECT_NEAR(after.mean, 0.527, 5e-4);
  EXPECT_NEAR(before.mse, 1.692, 5e-4);
  EXPECT_NEAR(after.mse, 0.318, 5e-4);
  EXPECT_NEAR(relative_reduction(before.mse, after.mse), 0.812, 5e-4);
  EXPECT_EQ(before.count, 6u);
  EXPECT_NEAR(before.max, 1.8992, 1e-4);
}

// Table 5 ("mean square error of the difference") from the Δ columns of Tables 3 and 4: a
// standard deviation, with n − 1 for the 0702 x column and n for the other three.
TEST(ErrorStatistics, Table5IsAStandardDeviationWithMixedNormalisation) {
  const std::vector<double> dx0702{-0.9949, -0.7184, -3.7728, -0.0389, 0.4265,
                                   0.4595,  -0.9681, -2.1938, -0.367,  -1.7777,
                                   2.1281,  0.432,   -0.4332, 1.4619,  0.5438};
  const std::vector<double> dy0702{0.819,   1.0325,  -1.539,  0.0478,  -0.4726,
                                   -0.5098, -0.761,  1.9055,  -0.5949, 1.8408,
                                   2.3449,  -1.9817, -0.4049, -1.6052, 1.2846};
  const std::vector<double> dx0712{2.9327,  1.9408,   -1.1732,  -0.6497, -3.274,   -2.619,  0.6072,
                                   -2.821,  -6.8288,  -4.6553,  -8.6072, -8.4332,  -4.0089, -7.7049,
                                   -9.9998, -11.9211, -10.2602, -4.0336, -10.2291, -17.2476};
  const std::vector<double> dy0712{-3.3028, -2.5779, 0.6018, 0.2876, 2.3408,  2.8682,  -0.6299,
                                   1.7982,  4.5862,  4.8297, 6.0021, 6.7076,  11.0142, 8.4709,
                                   9.0767,  11.2288, 9.9167, 11.281, 12.0803, 15.6062};
  EXPECT_NEAR(error_statistics(dx0702).sample_std, 1.4702, 5e-5);
  EXPECT_NEAR(error_statistics(dy0702).population_std, 1.3225, 3e-4);  // 1.3223 recomputed
  EXPECT_NEAR(error_statistics(dx0712).population_std, 5.0044, 5e-5);
  EXPECT_NEAR(error_statistics(dy0712).population_std, 5.2348, 5e-5);
  // Neither is the other normalisation.
  EXPECT_GT(std::abs(error_statistics(dx0702).population_std - 1.4702), 0.04);
  EXPECT_GT(std::abs(error_statistics(dx0712).sample_std - 5.0044), 0.1);
}

// Tables 6 and 7: the quaternion metric and the angles it hides.
TEST(ErrorStatistics, Table7IsTheMeanAbsoluteComponentDifference) {
  const std::vector<QuaternionComponents> real{{0.6865, -0.0656, 0.7057, 0.1623},
                                               {0.6865, -0.0658, 0.7058, 0.1621},
                                               {0.6864, -0.0659, 0.7059, 0.1619},
                                               {0.6865, -0.0658, 0.7058, 0.1621}};
  const std::vector<QuaternionComponents> before{{0.6882, 0.1548, 0.6928, 0.1498},
                                                 {0.6885, 0.1535, 0.6931, 0.1485},
                                                 {0.6883, 0.1546, 0.6928, 0.1495},
                                                 {0.6881, 0.1556, 0.6925, 0.1506}};
  const std::vector<QuaternionComponents> after{{0.7029, -0.0632, 0.7050, 0.0697},
                                                {0.7028, -0.0644, 0.7049, 0.0710},
                                                {0.7038, -0.0537, 0.7058, 0.0602},
                                                {0.7042, -0.0481, 0.7062, 0.0546}};
  const auto eb = quaternion_component_errors(before, real);
  const auto ea = quaternion_component_errors(after, real);
  const double table7_before[4] = {0.0018, 0.2204, 0.0130, 0.0125};
  for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(eb.mean_abs[i], table7_before[i], 6e-5) << i;
  EXPECT_NEAR(eb.mean_all, 0.0619, 5e-5);
  // After correction, q0 and q3 reproduce (0.0169, 0.0982) but q1 and q2 do not: the paper
  // prints 0.0024 and 0.0003, Table 6 gives 0.0084 and 0.0005 (0.0024 is row 1's q1 alone).
  EXPECT_NEAR(ea.mean_abs[0], 0.0169, 6e-5);
  EXPECT_NEAR(ea.mean_abs[3], 0.0982, 6e-5);
  EXPECT_NEAR(ea.mean_abs[1], 0.008425, 1e-6);
  EXPECT_NEAR(ea.mean_abs[2], 0.000525, 1e-6);
  // So the mean of all is 0.0310 (paper 0.0295) and the reduction 49.9 % (paper 52.3 %, which
  // is 1 − 0.0295 / 0.0619 of its printed means).
  EXPECT_NEAR(ea.mean_all, 0.0310, 1e-4);
  EXPECT_NEAR(relative_reduction(eb.mean_all, ea.mean_all), 0.499, 1e-3);
  EXPECT_NEAR(relative_reduction(0.0619, 0.0295), 0.523, 1e-3);
  // As rotation angles: Table 6's first row is 25.4° before and 10.8° after (normalised
  // quaternions; METHOD.md rounds it to 10.9°) — far from arcseconds.
  EXPECT_NEAR(quaternion_angle_deg(before[0], real[0]), 25.4, 0.05);
  EXPECT_NEAR(quaternion_angle_deg(after[0], real[0]), 10.78, 0.01);
}

TEST(ErrorStatistics, BadInput) {
  EXPECT_THROW(error_statistics(std::vector<double>{}), Error);
  EXPECT_THROW(error_statistics(std::vector<double>{1, std::nan("")}), Error);
  EXPECT_THROW(error_distances(std::vector<double>{1}, std::vector<double>{1, 2},
                               std::vector<double>{1}, std::vector<double>{1}),
               Error);
  EXPECT_THROW(relative_reduction(0, 1), Error);
  const auto one = error_statistics(std::vector<double>{2});
  EXPECT_EQ(one.sample_variance, 0);
  EXPECT_EQ(one.median, 2);
}

}  // namespace
}  // namespace startrail
