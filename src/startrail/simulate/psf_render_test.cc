// The pixel-integrated Gaussian PSF: flux conservation, unbiased centroids (also for an
// undersampled PSF, where point sampling would be biased), smear second moments.
#include "startrail/simulate/psf_render.h"

#include <gtest/gtest.h>

#include <cmath>

#include "startrail/core/error.h"

namespace startrail {
namespace {

struct Moments {
  double sum = 0, x = 0, y = 0, xx = 0, yy = 0;
};

Moments moments(const Image& img, double background = 0) {
  Moments m;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const double v = img.at(x, y) - background;
      m.sum += v;
      m.x += v * x;
      m.y += v * y;
    }
  m.x /= m.sum;
  m.y /= m.sum;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const double v = img.at(x, y) - background;
      m.xx += v * (x - m.x) * (x - m.x);
      m.yy += v * (y - m.y) * (y - m.y);
    }
  m.xx /= m.sum;
  m.yy /= m.sum;
  return m;
}

TEST(PsfRender, PointStarConservesFluxAndCentroidIsUnbiased) {
  for (double sigma : {0.8, 1.0, 2.5}) {
    for (double fx : {0.0, 0.25, 0.5, 0.8}) {
      const double x = 20.0 + fx, y = 17.0 + 0.37;
      Image img = render_stars(48, 40, {{{{x, y}}, 1000.0}}, sigma);
      const Moments m = moments(img);
      EXPECT_NEAR(m.sum, 1000.0, 1e-3) << sigma;
      EXPECT_NEAR(m.x, x, 1e-5) << "sigma " << sigma << " fx " << fx;
      EXPECT_NEAR(m.y, y, 1e-5);
      // Variance of the pixel-integrated Gaussian: σ² + 1/12 (the box of one pixel).
      EXPECT_NEAR(m.xx, sigma * sigma + 1.0 / 12.0, 1e-4) << sigma;
    }
  }
}

// An undersampled PSF has the known pixel-phase ("S-curve") centroid error. By Poisson
// summation of the pixel-integrated Gaussian sampled at integer pixels:
//   bias(c) = Σ_{k≥1} (−1)^k exp(−2π²σ²k²) sin(2πkc) / (πk),  c = fractional position.
TEST(PsfRender, UndersampledCentroidShowsTheExactPixelPhaseError) {
  const double sigma = 0.4;
  for (double fx : {0.0, 0.1, 0.25, 0.4, 0.5, 0.75}) {
    const double x = 20.0 + fx;
    const Moments m = moments(render_stars(48, 40, {{{{x, 17.0}}, 1000.0}}, sigma));
    double bias = 0;
    for (int k = 1; k <= 4; ++k)
      bias += std::pow(-1.0, k) * std::exp(-2 * M_PI * M_PI * sigma * sigma * k * k) *
              std::sin(2 * M_PI * k * fx) / (M_PI * k);
    EXPECT_NEAR(m.x - x, bias, 1e-6) << fx;
  }
}

TEST(PsfRender, PeakOfACentredStarIsTheErfSquared) {
  StarStamp st = render_star_stamp({{10, 10}}, 500.0, {}, 21, 21);
  const double f = std::erf(0.5 / std::sqrt(2.0));
  EXPECT_NEAR(st.peak, 500.0 * f * f, 1e-4);
  EXPECT_NEAR(st.sum, 500.0, 1e-3);
}

TEST(PsfRender, StraightSmearHasUniformSecondMoment) {
  const double len = 12.0;
  auto path = straight_path(30, 20, 30 + len, 20, 0.2);
  EXPECT_LE(len / static_cast<double>(path.size()), 0.2 + 1e-12);
  Image img = render_stars(80, 40, {{path, 2000.0}}, 1.0);
  const Moments m = moments(img);
  EXPECT_NEAR(m.x, 30 + len / 2, 1e-6);
  EXPECT_NEAR(m.y, 20, 1e-6);
  // Uniform segment of length L: L²/12, sampled at n midpoints: L²/12·(1 − 1/n²).
  const double n = static_cast<double>(path.size());
  EXPECT_NEAR(m.xx, 1.0 + 1.0 / 12 + len * len / 12 * (1 - 1 / (n * n)), 1e-4);
  EXPECT_NEAR(m.yy, 1.0 + 1.0 / 12, 1e-4);
}

TEST(PsfRender, StarsOffTheImageAreClippedOrSkipped) {
  StarStamp gone = render_star_stamp({{-50, 10}}, 100.0, {}, 30, 30);
  EXPECT_EQ(gone.nx, 0);
  StarStamp half = render_star_stamp({{-0.5, 10}}, 100.0, {}, 30, 30);
  EXPECT_GT(half.nx, 0);
  EXPECT_NEAR(half.sum, 50.0, 1e-3);  // the edge of pixel 0 is at x = −½
  EXPECT_EQ(half.x0, 0);
  EXPECT_THROW(render_star_stamp({}, 1.0, {}, 10, 10), Error);
  PsfRenderOptions bad;
  bad.sigma_px = 0;
  EXPECT_THROW(render_star_stamp({{1, 1}}, 1.0, bad, 10, 10), Error);
}

TEST(PsfRender, RenderStarsNoiseHasTheRequestedLevelAndIsSeeded) {
  SyntheticNoise nz;
  nz.background = 100;
  nz.gaussian_sigma = 7.0;
  nz.seed = 9;
  Image a = render_stars(256, 256, {}, 1.0, nz);
  Image b = render_stars(256, 256, {}, 1.0, nz);
  EXPECT_EQ(a.data, b.data);
  nz.seed = 10;
  Image c = render_stars(256, 256, {}, 1.0, nz);
  EXPECT_NE(a.data, c.data);
  double s = 0, s2 = 0;
  for (float v : a.data) {
    s += v;
    s2 += double(v) * v;
  }
  const double n = static_cast<double>(a.data.size());
  EXPECT_NEAR(s / n, 100.0, 0.1);
  EXPECT_NEAR(std::sqrt(s2 / n - (s / n) * (s / n)), 7.0, 0.07);
}

TEST(PsfRender, SyntheticStarTruthIsThePathMean) {
  SyntheticStar s{straight_path(0, 0, 10, 4), 1.0};
  EXPECT_NEAR(s.mean_position().x(), 5.0, 1e-12);
  EXPECT_NEAR(s.mean_position().y(), 2.0, 1e-12);
}

}  // namespace
}  // namespace startrail
