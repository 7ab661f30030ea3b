#include "startrail/track/assignment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <numeric>
#include <random>

#include "startrail/core/random.h"

namespace startrail {
namespace {

const double kInf = std::numeric_limits<double>::infinity();

// Objective of assignment.h: sum over pairs of (cost − limit); pairs at >= limit forbidden.
double objective(const Eigen::MatrixXd& c, const std::vector<int>& m, double limit) {
  double s = 0;
  for (std::size_t r = 0; r < m.size(); ++r)
    if (m[r] >= 0) s += c(static_cast<Eigen::Index>(r), m[r]) - limit;
  return s;
}

// Exhaustive optimum over all partial matchings (small sizes only).
double brute_force(const Eigen::MatrixXd& c, double limit, std::size_t row,
                   std::vector<char>& used) {
  if (row == static_cast<std::size_t>(c.rows())) return 0;
  double best = brute_force(c, limit, row + 1, used);  // row unmatched
  for (Eigen::Index j = 0; j < c.cols(); ++j) {
    const double v = c(static_cast<Eigen::Index>(row), j);
    if (used[j] || !std::isfinite(v) || !(v < limit)) continue;
    used[j] = 1;
    best = std::min(best, v - limit + brute_force(c, limit, row + 1, used));
    used[j] = 0;
  }
  return best;
}

TEST(Assignment, HandCheckedThreeByThree) {
  // Greedy (cheapest pair first: the 1) ends at 1 + 9 + 3 = 13; the optimum is 2 + 2 + 3 = 7.
  Eigen::MatrixXd c(3, 3);
  c << 1, 2, 9,  //
      2, 9, 9,   //
      9, 9, 3;
  // Row 0 -> col 1 (2), row 1 -> col 0 (2), row 2 -> col 2 (3).
  const auto m = solve_assignment(c, 100.0);
  EXPECT_EQ(m, (std::vector<int>{1, 0, 2}));
}

TEST(Assignment, PairsAtOrAboveLimitAreNeverMade) {
  Eigen::MatrixXd c(2, 2);
  c << 0.5, kInf,  //
      kInf, 3.0;
  const auto m = solve_assignment(c, 2.0);
  EXPECT_EQ(m, (std::vector<int>{0, -1}));
}

TEST(Assignment, RectangularBothWays) {
  Eigen::MatrixXd c(2, 4);
  c << 5, 4, 1, 9,  //
      5, 4, 2, 9;
  // Row 0 takes col 2 (1); row 1 then col 1 (4): total 5 < 2 + 4 + ... alternatives.
  EXPECT_EQ(solve_assignment(c, 100.0), (std::vector<int>{2, 1}));
  const Eigen::MatrixXd t = c.transpose();
  EXPECT_EQ(solve_assignment(t, 100.0), (std::vector<int>{-1, 1, 0, -1}));
}

TEST(Assignment, MatchesBruteForceOnRandomGatedMatrices) {
  auto rng = make_rng(42, 7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> size(1, 6);
  for (int trial = 0; trial < 300; ++trial) {
    const int r = size(rng), cc = size(rng);
    Eigen::MatrixXd c(r, cc);
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < cc; ++j) c(i, j) = u(rng) < 0.35 ? kInf : 3.0 * u(rng);
    const double limit = 2.0;
    const auto m = solve_assignment(c, limit);
    // Valid matching: every column once, no forbidden pair.
    std::vector<int> seen(static_cast<std::size_t>(cc), 0);
    for (int i = 0; i < r; ++i) {
      if (m[i] < 0) continue;
      ASSERT_LT(c(i, m[i]), limit);
      ASSERT_EQ(seen[m[i]]++, 0);
    }
    std::vector<char> used(static_cast<std::size_t>(cc), 0);
    EXPECT_NEAR(objective(c, m, limit), brute_force(c, limit, 0, used), 1e-9) << trial;
    // The sparse solver (component split) reaches the same optimum.
    std::vector<AssignmentEdge> edges;
    for (int i = 0; i < r; ++i)
      for (int j = 0; j < cc; ++j)
        if (std::isfinite(c(i, j))) edges.push_back({i, j, c(i, j)});
    const auto ms = solve_sparse_assignment(r, cc, edges, limit);
    EXPECT_NEAR(objective(c, ms, limit), objective(c, m, limit), 1e-9) << trial;
  }
}

TEST(Assignment, EmptyAndInvalid) {
  EXPECT_TRUE(solve_assignment(Eigen::MatrixXd(0, 3), 1.0).empty());
  EXPECT_EQ(solve_assignment(Eigen::MatrixXd(2, 0), 1.0), (std::vector<int>{-1, -1}));
  EXPECT_THROW(solve_sparse_assignment(1, 1, {{0, 1, 0.0}}, 1.0), std::exception);
}

}  // namespace
}  // namespace startrail
