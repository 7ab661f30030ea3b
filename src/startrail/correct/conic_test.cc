#include "startrail/correct/conic.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace startrail {
namespace {

// Every expected point is found within tol, and nothing else.
void expect_points(const ConicIntersection& r, std::vector<Vec2> expected, double tol) {
  ASSERT_FALSE(r.infinite);
  ASSERT_EQ(r.count, static_cast<int>(expected.size()));
  std::vector<bool> used(expected.size(), false);
  for (int i = 0; i < r.count; ++i) {
    const Vec2& p = r.points[static_cast<std::size_t>(i)];
    bool matched = false;
    for (std::size_t j = 0; j < expected.size(); ++j) {
      if (used[j]) continue;
      if (std::hypot(p.x - expected[j].x, p.y - expected[j].y) <= tol) {
        used[j] = matched = true;
        break;
      }
    }
    if (!matched) {
      std::string want;
      for (const Vec2& e : expected)
        want += " (" + std::to_string(e.x) + ", " + std::to_string(e.y) + ")";
      ADD_FAILURE() << "unexpected point (" << p.x << ", " << p.y << "), want" << want;
    }
  }
}

Conic circle(double cx, double cy, double r) {
  return {1, 0, 1, -2 * cx, -2 * cy, cx * cx + cy * cy - r * r};
}

TEST(Conic, EvaluateAndFrame) {
  const Conic c = circle(3, -2, 5);
  EXPECT_DOUBLE_EQ(c(8, -2), 0);
  EXPECT_DOUBLE_EQ(c(3, 3), 0);
  // The same curve in u = (x − 1)/2, v = (y + 4)/2: (8, −2) -> (3.5, 1).
  const Conic u = c.in_frame(1, -4, 2);
  EXPECT_NEAR(u(3.5, 1), 0, 1e-12);
  EXPECT_NEAR(u(1, 3.5), 0, 1e-12);
  EXPECT_NEAR(u(0, 0), c(1, -4), 1e-12);
}

TEST(Conic, TwoCirclesMeetTwice) {
  expect_points(intersect_conics(circle(0, 0, 5), circle(6, 0, 5)), {{3, 4}, {3, -4}}, 1e-12);
}

TEST(Conic, TangentCirclesMeetOnce) {
  expect_points(intersect_conics(circle(0, 0, 1), circle(2, 0, 1)), {{1, 0}}, 1e-7);
  // Internal tangency.
  expect_points(intersect_conics(circle(0, 0, 2), circle(1, 0, 1)), {{2, 0}}, 1e-7);
}

TEST(Conic, DisjointAndConcentricCirclesDoNotMeet) {
  EXPECT_EQ(intersect_conics(circle(0, 0, 1), circle(5, 0, 1)).count, 0);
  EXPECT_EQ(intersect_conics(circle(0, 0, 1), circle(0, 0, 2)).count, 0);
  EXPECT_FALSE(intersect_conics(circle(0, 0, 1), circle(0, 0, 2)).infinite);
}

TEST(Conic, EllipseAndHyperbolaMeetFourTimes) {
  const Conic ellipse{0.25, 0, 1, 0, 0, -1};  // x²/4 + y² = 1
  const Conic hyperbola{1, 0, -1, 0, 0, -1};  // x² − y² = 1
  const double x = std::sqrt(1.6), y = std::sqrt(0.6);
  expect_points(intersect_conics(ellipse, hyperbola), {{x, y}, {x, -y}, {-x, y}, {-x, -y}}, 1e-12);
}

TEST(Conic, EllipseAndCircleTangentTwice) {
  const Conic ellipse{0.25, 0, 1, 0, 0, -1};  // touches the unit circle at (0, ±1)
  expect_points(intersect_conics(ellipse, circle(0, 0, 1)), {{0, 1}, {0, -1}}, 1e-7);
}

TEST(Conic, ParallelLinePairsDoNotMeet) {
  const Conic p{1, 0, 0, 0, 0, -1};  // x = ±1
  const Conic q{1, 0, 0, 0, 0, -4};  // x = ±2
  const ConicIntersection r = intersect_conics(p, q);
  EXPECT_EQ(r.count, 0);
  EXPECT_FALSE(r.infinite);
}

TEST(Conic, LinePairAndCircle) {
  const Conic cross{0, 1, 0, 0, 0, 0};  // xy = 0: the two axes
  expect_points(intersect_conics(cross, circle(0, 0, 1)), {{1, 0}, {-1, 0}, {0, 1}, {0, -1}},
                1e-12);
  // Two crossing line pairs: x² − y² = 0 and xy − x − y + 1 = (x − 1)(y − 1) = 0.
  const Conic diagonals{1, 0, -1, 0, 0, 0};
  const Conic shifted{0, 1, 0, -1, -1, 1};
  expect_points(intersect_conics(diagonals, shifted), {{1, 1}, {1, -1}, {-1, 1}}, 1e-12);
}

TEST(Conic, DoubleLineAndCircle) {
  const Conic double_line{0, 0, 1, 0, 0, 0};  // y² = 0
  expect_points(intersect_conics(double_line, circle(0, 0, 1)), {{1, 0}, {-1, 0}}, 1e-9);
}

TEST(Conic, CoincidentConicsAreInfinite) {
  const Conic e{0.25, 0.1, 1, 0.3, -0.2, -1};
  Conic e3 = e;
  for (double* v : {&e3.a, &e3.b, &e3.c, &e3.d, &e3.e, &e3.f}) *v *= -3;
  EXPECT_TRUE(intersect_conics(e, e3).infinite);
  EXPECT_TRUE(intersect_conics(e, e).infinite);
  // Sharing a whole line: xy = 0 and x(x + y − 1) = 0 share x = 0.
  const Conic xy{0, 1, 0, 0, 0, 0};
  const Conic x_line_pair{1, 1, 0, -1, 0, 0};
  EXPECT_TRUE(intersect_conics(xy, x_line_pair).infinite);
  // The zero conic is every point.
  EXPECT_TRUE(intersect_conics(Conic{}, e).infinite);
}

TEST(Conic, NanGivesNothing) {
  const Conic bad{std::nan(""), 0, 1, 0, 0, -1};
  const ConicIntersection r = intersect_conics(bad, circle(0, 0, 1));
  EXPECT_EQ(r.count, 0);
  EXPECT_FALSE(r.infinite);
}

// Two random members of the pencil of conics through four chosen points meet exactly there.
// Points at pixel scale (0..1024) with pixel-scale coefficients, solved in the image frame.
TEST(Conic, RandomConicsThroughFourPointsRecoverThem) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> coord(0, 1024), mix(-1, 1);
  const ConicFrame frame{511.5, 511.5, 512};
  int trials = 0;
  for (int t = 0; t < 300; ++t) {
    std::vector<Vec2> pts(4);
    for (auto& p : pts) p = {coord(rng), coord(rng)};
    // Skip nearly collinear triples (then the pencil holds a line pair through 3 points,
    // the 4-point set is still exact but the test's tolerance would need to grow).
    bool ok = true;
    for (int i = 0; i < 4 && ok; ++i)
      for (int j = i + 1; j < 4 && ok; ++j)
        for (int k = j + 1; k < 4 && ok; ++k) {
          const double area = std::abs((pts[j].x - pts[i].x) * (pts[k].y - pts[i].y) -
                                       (pts[k].x - pts[i].x) * (pts[j].y - pts[i].y));
          ok = area > 2000;  // px²
        }
    if (!ok) continue;
    // The pencil through the points, built in the frame (where it is well conditioned) and
    // expressed in pixel coordinates: P(x) = U((x − c)/s).
    Eigen::Matrix<double, 4, 6> m;
    for (int i = 0; i < 4; ++i) {
      const double u = (pts[static_cast<std::size_t>(i)].x - frame.cx) / frame.scale;
      const double v = (pts[static_cast<std::size_t>(i)].y - frame.cy) / frame.scale;
      m.row(i) << u * u, u * v, v * v, u, v, 1;
    }
    const Eigen::MatrixXd kernel =
        Eigen::HouseholderQR<Eigen::MatrixXd>(Eigen::FullPivLU<Eigen::MatrixXd>(m).kernel())
            .householderQ() *
        Eigen::MatrixXd::Identity(6, 2);
    ASSERT_EQ(kernel.cols(), 2);
    auto member = [&](double angle) {
      const Eigen::VectorXd k = std::cos(angle) * kernel.col(0) + std::sin(angle) * kernel.col(1);
      return Conic{k[0], k[1], k[2], k[3], k[4], k[5]}.in_frame(
          -frame.cx / frame.scale, -frame.cy / frame.scale, 1 / frame.scale);
    };
    // Two members at least 30° apart in the pencil (nearby members meet at shallow angles).
    const double angle = 3.14159 * (mix(rng) + 1);
    const Conic p = member(angle), q = member(angle + 0.5236 + 2.09 * (mix(rng) + 1));
    const ConicIntersection r = intersect_conics(p, q, frame);
    expect_points(r, pts, 1e-6);
    if (::testing::Test::HasFailure()) {
      ADD_FAILURE() << "trial " << t;
      return;
    }
    ++trials;
  }
  EXPECT_GT(trials, 100);
}

// Pixel-scale ellipses whose coefficients span 1e-5 .. 1e5: without the frame the
// constant term dominates; with it the points are exact.
TEST(Conic, PixelScaleEllipses) {
  // (x − 500)²/300² + (y − 400)²/200² = 1 and the circle of radius 250 about (500, 400).
  const double a2 = 300.0 * 300.0, b2 = 200.0 * 200.0;
  const Conic e{1 / a2, 0, 1 / b2, -1000 / a2, -800 / b2, 250000 / a2 + 160000 / b2 - 1};
  const Conic c = circle(500, 400, 250);
  // x'² (1/a2 − 1/b2) = 1 − 250²/b2 with x' = x − 500.
  const double xp = std::sqrt((1 - 62500 / b2) / (1 / a2 - 1 / b2));
  const double yp = std::sqrt(62500 - xp * xp);
  const std::vector<Vec2> expected{
      {500 + xp, 400 + yp}, {500 + xp, 400 - yp}, {500 - xp, 400 + yp}, {500 - xp, 400 - yp}};
  expect_points(intersect_conics(e, c, ConicFrame{511.5, 511.5, 512}), expected, 1e-8);
}

}  // namespace
}  // namespace startrail
