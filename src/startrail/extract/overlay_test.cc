#include "startrail/extract/overlay.h"

#include <gtest/gtest.h>

#include <cmath>

#include "startrail/core/random.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/synthetic_test_frames.h"

namespace startrail {
namespace {

bool same(Rgb a, Rgb b) { return a.r == b.r && a.g == b.g && a.b == b.b; }

// Colour of the picture at (x, y).
Rgb colour_at(const IndexedImage& pic, int x, int y) { return pic.palette[pic.at(x, y)]; }

TEST(ExtractOverlay, StarsWhiteSkyDarkRingsColouredByFlag) {
  Image img(200, 120);
  auto rng = make_rng(5);
  synthetic::add_star(img, 50.3, 60.2, 1.2, 20000);
  synthetic::add_star(img, 150.6, 40.4, 1.2, 8000);
  synthetic::add_noise(img, rng, 100, 5);
  std::vector<StarPoint> pts = extract_star_points(img).points;
  ASSERT_EQ(pts.size(), 2u);
  pts[1].flags |= kFlagBlended;
  StarPoint streak;  // a streak far from both stars, along +x
  streak.x = 100;
  streak.y = 100;
  streak.pixels = 10;
  streak.flags = kFlagStreak | kFlagSaturated;
  streak.streak_length = 20;
  pts.push_back(streak);
  const IndexedImage pic = render_extraction_overlay(img, pts);
  ASSERT_EQ(pic.width, 200);
  ASSERT_EQ(pic.height, 120);
  for (const auto& p : pts) {
    const int cx = static_cast<int>(std::lround(p.x)), cy = static_cast<int>(std::lround(p.y));
    const double r = std::max(4.0, 2.0 * std::sqrt(p.pixels / M_PI) + 2.0);
    const Rgb want = p.flags & kFlagBlended     ? kMagenta
                     : p.flags & kFlagSaturated ? kYellow
                                                : kGreen;
    // ring pixels on the 2 px wide ring, below and above the centre
    EXPECT_TRUE(same(colour_at(pic, cx, static_cast<int>(std::lround(p.y + r))), want)) << p.x;
    EXPECT_TRUE(same(colour_at(pic, cx, static_cast<int>(std::lround(p.y - r - 1))), want)) << p.x;
    if (p.flags & kFlagStreak) {
      EXPECT_TRUE(same(colour_at(pic, cx, cy), kCyan));
      EXPECT_TRUE(same(colour_at(pic, cx + 9, cy), kCyan));
    } else {
      EXPECT_GE(colour_at(pic, cx, cy).r, 120) << "star core bright (the brighter one white)";
      EXPECT_EQ(colour_at(pic, cx, cy).r, colour_at(pic, cx, cy).b) << "grey";
    }
  }
  // The sky: mostly black, noise dark grey; not washed out.
  double sky = 0;
  int n = 0;
  for (int x = 0; x < 200; ++x) {
    sky += colour_at(pic, x, 5).r;
    ++n;
  }
  EXPECT_LT(sky / n, 50);
}

}  // namespace
}  // namespace startrail
