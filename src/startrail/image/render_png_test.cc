#include "startrail/image/render_png.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/test_util.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;

TEST(RenderPng, PercentileIsNearestRank) {
  Image img(10, 1);
  for (int i = 0; i < 10; ++i) img.data[i] = static_cast<float>(9 - i);  // 9..0
  EXPECT_EQ(image_percentile(img, 0), 0.0f);
  EXPECT_EQ(image_percentile(img, 100), 9.0f);
  EXPECT_EQ(image_percentile(img, 50), 5.0f);  // rank round(0.5 * 9) = 5 (of 0..9)
  EXPECT_THROW(image_percentile(Image(), 50), Error);
}

TEST(RenderPng, LinearStretchMapsPercentilesToBlackAndWhite) {
  Image img(101, 1);
  for (int i = 0; i <= 100; ++i) img.data[i] = static_cast<float>(i * 10);  // 0..1000
  StretchOptions o;
  o.stretch = Stretch::kLinear;
  o.low_percentile = 10;   // value 100
  o.high_percentile = 90;  // value 900
  RgbImage r = render_grey(img, o);
  ASSERT_EQ(r.width, 101);
  EXPECT_EQ(r.at(5, 0)[0], 0);     // below low
  EXPECT_EQ(r.at(10, 0)[0], 0);    // at low
  EXPECT_EQ(r.at(50, 0)[0], 128);  // (500-100)/800 * 255 = 127.5 -> 128
  EXPECT_EQ(r.at(90, 0)[1], 255);
  EXPECT_EQ(r.at(100, 0)[2], 255);
  // asinh brightens the faint end but keeps the ends and the order.
  o.stretch = Stretch::kAsinh;
  RgbImage a = render_grey(img, o);
  EXPECT_EQ(a.at(10, 0)[0], 0);
  EXPECT_EQ(a.at(90, 0)[0], 255);
  EXPECT_GT(a.at(20, 0)[0], r.at(20, 0)[0]);
  for (int x = 11; x <= 90; ++x) EXPECT_GE(a.at(x, 0)[0], a.at(x - 1, 0)[0]);
}

TEST(RenderPng, DefaultStretchKeepsNoisySkyDarkAndStarsBright) {
  // Sky 1000 ADU with Gaussian-like noise σ ≈ 100 (sum of uniforms), 5 stars of peak 800.
  Image img(256, 256);
  std::uint32_t state = 12345;
  auto uniform = [&] {
    state = state * 1664525u + 1013904223u;
    return static_cast<double>(state >> 8) / 16777216.0;
  };
  for (float& v : img.data) {
    double s = 0;
    for (int k = 0; k < 12; ++k) s += uniform();
    v = static_cast<float>(1000.0 + 100.0 * (s - 6.0));
  }
  for (int k = 0; k < 5; ++k) {
    for (int dy = -3; dy <= 3; ++dy) {
      for (int dx = -3; dx <= 3; ++dx) {
        img.at(40 + 40 * k + dx, 128 + dy) +=
            static_cast<float>(800.0 * std::exp(-0.5 * (dx * dx + dy * dy) / 1.2));
      }
    }
  }
  const RgbImage r = render_grey(img);
  double sky = 0;
  for (int x = 0; x < 256; ++x) sky += r.at(x, 20)[0];
  EXPECT_LT(sky / 256, 50) << "the noisy sky stays dark on average";
  for (int k = 0; k < 5; ++k) EXPECT_GE(r.at(40 + 40 * k, 128)[0], 200) << "star " << k;
  // The former default (1 %–99.9 %, softness 0.02) washed the same sky out to light grey.
  StretchOptions old;
  old.low_percentile = 1.0;
  old.high_percentile = 99.9;
  old.asinh_softness = 0.02;
  const RgbImage w = render_grey(img, old);
  double washed = 0;
  for (int x = 0; x < 256; ++x) washed += w.at(x, 20)[0];
  EXPECT_GT(washed / 256, 150);
}

TEST(RenderPng, FlatImageWithOneStarStillShowsTheStar) {
  Image img(50, 50, 100.0f);
  img.at(20, 30) = 5000.0f;
  RgbImage r = render_grey(img);
  EXPECT_EQ(r.at(20, 30)[0], 255);
  EXPECT_EQ(r.at(0, 0)[0], 0);
}

TEST(RenderPng, MarkersLandWherePixelCoordinatesSay) {
  RgbImage img(40, 30);
  draw_cross(img, 10, 5, 3, kRed);
  EXPECT_EQ(img.at(10, 5)[0], 255);
  EXPECT_EQ(img.at(13, 5)[0], 255);
  EXPECT_EQ(img.at(10, 2)[0], 255);
  EXPECT_EQ(img.at(11, 6)[0], 0);
  draw_circle(img, 25, 15, 5, kGreen);
  EXPECT_EQ(img.at(30, 15)[1], 255);
  EXPECT_EQ(img.at(25, 10)[1], 255);
  EXPECT_EQ(img.at(25, 15)[1], 0);  // centre untouched
  int lit = 0;
  for (int y = 0; y < 30; ++y) {
    for (int x = 0; x < 40; ++x) {
      if (img.at(x, y)[1] == 255) {
        ++lit;
        EXPECT_NEAR(std::hypot(x - 25, y - 15), 5.0, 0.75) << x << "," << y;
      }
    }
  }
  EXPECT_GT(lit, 20);
  draw_line(img, 0, 29, 39, 29, kBlue);
  EXPECT_EQ(img.at(20, 29)[2], 255);
  draw_x(img, 5, 20, 2, kYellow);
  EXPECT_EQ(img.at(7, 22)[0], 255);
  EXPECT_EQ(img.at(3, 18)[1], 255);
  // Off-picture and non-finite drawing is clipped, not a crash.
  draw_circle(img, -100, 1e12, 1e9, kWhite);
  draw_line(img, -1e300, 0, 1e300, 5, kWhite);
  draw_cross(img, NAN, 3, 4, kWhite);
  draw_pixel(img, 40, 30, kWhite);
}

TEST(RenderPng, OverlayRoundTripsThroughPng) {
  const fs::path dir = testing_util::scratch_dir();
  Image star(32, 24, 50.0f);
  star.at(3, 1) = 4000.0f;
  RgbImage r = render_grey(star);
  draw_circle(r, 3, 1, 4, kRed);
  write_png_rgb(dir / "overlay.png", r);
  Image back = read_image(dir / "overlay.png");
  EXPECT_NEAR(back.at(3, 1), 255.0f, 1e-3);        // white star
  EXPECT_NEAR(back.at(7, 1), 0.299f * 255, 1e-3);  // red ring, as luma
  EXPECT_NEAR(back.at(20, 20), 0.0f, 1e-3);        // dark sky
}

// The fast paths (histogram percentiles, table stretch) against the definitions computed
// directly: sorted nearest rank, and the stretch evaluated per pixel in double.
TEST(RenderPng, FastStretchEqualsThePerPixelDefinition) {
  std::uint32_t seed = 7;
  auto next = [&] {
    seed = seed * 1664525u + 1013904223u;
    return static_cast<double>(seed >> 8) / 16777216.0;
  };
  for (int trial = 0; trial < 4; ++trial) {
    Image img(257, 131);
    for (float& v : img.data) {
      // Integer sky with stars (trial 0, 1) or float values spanning decades (2, 3).
      v = trial < 2 ? std::round(static_cast<float>(100 + 20 * next() +
                                                    (next() < 0.01 ? 3e4 * next() : 0)))
                    : static_cast<float>(std::exp(12 * next()) - 50);
    }
    img.data[5] = -1e6f;  // far below the rest
    std::vector<float> sorted(img.data.begin(), img.data.end());
    std::sort(sorted.begin(), sorted.end());
    StretchOptions o;
    o.stretch = trial % 2 == 0 ? Stretch::kAsinh : Stretch::kLinear;
    const auto rank = [&](double p) {
      return sorted[static_cast<std::size_t>(
          std::lround(p / 100 * static_cast<double>(sorted.size() - 1)))];
    };
    for (double p : {0.0, 1.0, 37.5, 99.9, 100.0}) EXPECT_EQ(image_percentile(img, p), rank(p));
    const double lo = rank(o.low_percentile), hi = rank(o.high_percentile);
    const double norm = std::asinh(1.0 / o.asinh_softness);
    const RgbImage r = render_grey(img, o);
    int mismatches = 0;
    for (std::size_t i = 0; i < img.data.size(); ++i) {
      double t = std::clamp((static_cast<double>(img.data[i]) - lo) / (hi - lo), 0.0, 1.0);
      if (o.stretch == Stretch::kAsinh) t = std::asinh(t / o.asinh_softness) / norm;
      const auto g = static_cast<std::uint8_t>(std::lround(std::clamp(t, 0.0, 1.0) * 255.0));
      if (r.rgb[3 * i] != g) ++mismatches;
    }
    EXPECT_EQ(mismatches, 0) << "trial " << trial;
  }
}

}  // namespace
}  // namespace startrail
