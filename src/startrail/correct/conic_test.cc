#include "startrail/correct/conic.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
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

namespace startrail {
namespace {

// Independent check on random conic pairs: the real roots of the resultant quartic in x
// (companion-matrix eigenvalues) give the intersections; the pencil finds the same ones.
// Trials whose roots are ambiguous (nearly real, nearly double) are skipped.
TEST(Conic, RandomPairsAgreeWithTheResultantQuartic) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> coef(-1, 1);
  int compared = 0, points = 0;
  int by_count[5] = {0, 0, 0, 0, 0};
  for (int t = 0; t < 2000; ++t) {
    const Conic p{coef(rng), coef(rng), coef(rng), coef(rng), coef(rng), coef(rng)};
    const Conic q{coef(rng), coef(rng), coef(rng), coef(rng), coef(rng), coef(rng)};
    // As quadratics in y: P = p2 y² + p1(x) y + p0(x), p1 = b x + e, p0 = a x² + d x + f.
    using Poly = std::array<double, 5>;  // coefficients of x^0..x^4
    auto mul = [](const Poly& u, const Poly& v) {
      Poly r{};
      for (int i = 0; i < 5; ++i)
        for (int j = 0; i + j < 5; ++j) r[i + j] += u[i] * v[j];
      return r;
    };
    auto sub = [](const Poly& u, const Poly& v) {
      Poly r{};
      for (int i = 0; i < 5; ++i) r[i] = u[i] - v[i];
      return r;
    };
    const Poly p2{p.c}, q2{q.c}, p1{p.e, p.b}, q1{q.e, q.b}, p0{p.f, p.d, p.a}, q0{q.f, q.d, q.a};
    const Poly u = sub(mul(p2, q0), mul(q2, p0));  // p2 q0 − q2 p0
    const Poly v = sub(mul(p2, q1), mul(q2, p1));  // p2 q1 − q2 p1
    const Poly w = sub(mul(p1, q0), mul(q1, p0));  // p1 q0 − q1 p0
    const Poly res = sub(mul(u, u), mul(v, w));    // resultant in x, degree <= 4
    if (std::abs(res[4]) < 1e-3) continue;
    Eigen::Matrix4d companion = Eigen::Matrix4d::Zero();
    for (int i = 0; i < 3; ++i) companion(i + 1, i) = 1;
    for (int i = 0; i < 4; ++i) companion(i, 3) = -res[static_cast<std::size_t>(i)] / res[4];
    const Eigen::Vector4cd roots = companion.eigenvalues();
    std::vector<Vec2> expected;
    bool ambiguous = false;
    for (int i = 0; i < 4; ++i) {
      const double im = std::abs(roots[i].imag()), re = roots[i].real();
      if (im > 1e-7 && im < 1e-2) ambiguous = true;
      if (im > 1e-7) continue;
      const double vx = ((v[1] * re) + v[0]), ux = (u[2] * re + u[1]) * re + u[0];
      if (std::abs(vx) < 1e-3 || std::abs(re) > 50) {
        ambiguous = true;
        continue;
      }
      expected.push_back({re, -ux / vx});
    }
    for (std::size_t i = 0; i < expected.size(); ++i)
      for (std::size_t j = i + 1; j < expected.size(); ++j)
        if (std::hypot(expected[i].x - expected[j].x, expected[i].y - expected[j].y) < 1e-2)
          ambiguous = true;
    for (const Vec2& e : expected)
      if (std::abs(e.y) > 50) ambiguous = true;
    if (ambiguous) continue;
    expect_points(intersect_conics(p, q), expected, 1e-6);
    if (::testing::Test::HasFailure()) {
      ADD_FAILURE() << "trial " << t;
      return;
    }
    ++compared;
    points += static_cast<int>(expected.size());
    ++by_count[expected.size()];
  }
  EXPECT_GT(compared, 1000);
  EXPECT_GT(by_count[0], 50);
  EXPECT_GT(by_count[2], 300);
  EXPECT_GT(by_count[4], 50);
  std::printf("compared %d random pairs (%d points): 0/2/4 real points: %d/%d/%d\n", compared,
              points, by_count[0], by_count[2], by_count[4]);
}

}  // namespace
}  // namespace startrail
