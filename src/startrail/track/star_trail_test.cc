#include "startrail/track/star_trail.h"

#include <gtest/gtest.h>

#include <fstream>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("startrail_star_trail_test_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

Trajectory line(int id, double x0, double y0, double dx, double dy, int n) {
  Trajectory t;
  t.id = id;
  for (int k = 0; k < n; ++k) {
    StarPoint p;
    p.frame = k;
    p.time_s = k;
    p.x = x0 + dx * k;
    p.y = y0 + dy * k;
    t.points.push_back(p);
  }
  return t;
}

bool is(const RgbImage& img, int x, int y, Rgb c) {
  const std::uint8_t* p = img.at(x, y);
  return p[0] == c.r && p[1] == c.g && p[2] == c.b;
}

TEST(StarTrail, PolylinesOnBlack) {
  const std::vector<Trajectory> t = {line(1, 10, 10, 10, 0, 5), line(2, 10, 30, 0, 5, 4)};
  const RgbImage img = render_star_trail(t);
  // Auto size: largest coordinate + 1, at least 16.
  EXPECT_EQ(img.width, 51);
  EXPECT_EQ(img.height, 46);
  const Rgb c1 = trajectory_colour(1), c2 = trajectory_colour(2);
  EXPECT_FALSE(c1.r == c2.r && c1.g == c2.g && c1.b == c2.b);
  for (int x = 10; x <= 50; ++x) EXPECT_TRUE(is(img, x, 10, c1)) << x;  // the whole segment
  for (int y = 30; y <= 45; ++y) EXPECT_TRUE(is(img, 10, y, c2)) << y;
  EXPECT_TRUE(is(img, 11, 11, c1));  // the 3 × 3 dot at a point
  EXPECT_TRUE(is(img, 30, 25, {0, 0, 0}));
  EXPECT_TRUE(is(img, 0, 0, {0, 0, 0}));
  std::size_t lit = 0;
  for (std::size_t i = 0; i < img.rgb.size(); i += 3)
    lit += img.rgb[i] | img.rgb[i + 1] | img.rgb[i + 2] ? 1 : 0;
  // 41 + 16 line pixels, dots add 8 around each of the 9 points minus overlaps: well below 200.
  EXPECT_GT(lit, 57u);
  EXPECT_LT(lit, 200u);
}

TEST(StarTrail, MaxStackAndImageFolder) {
  const fs::path dir = scratch("stack");
  for (int k = 0; k < 3; ++k) {
    Image img(32, 24, 100.0f);
    img.at(5 + 10 * k, 7) = 1000.0f * static_cast<float>(k + 1);
    write_fits_u16(dir / ("frame_" + std::to_string(k) + ".fits"), img);
  }
  std::ofstream(dir / "notes.txt") << "not an image\n";
  const auto files = list_image_files(dir);
  ASSERT_EQ(files.size(), 3u);
  EXPECT_EQ(files[0].filename(), "frame_0.fits");
  const Image m = max_stack(files);
  EXPECT_EQ(m.at(5, 7), 1000.0f);
  EXPECT_EQ(m.at(15, 7), 2000.0f);
  EXPECT_EQ(m.at(25, 7), 3000.0f);
  EXPECT_EQ(m.at(0, 0), 100.0f);
  // Grey picture (R = G = B) of the stack; brightest pixel white, sky dark.
  StarTrailOptions o;
  o.draw_trajectories = false;
  const RgbImage pic = render_star_trail({line(1, 0, 0, 1, 1, 10)}, o, &m);
  EXPECT_EQ(pic.width, 32);
  for (std::size_t i = 0; i < pic.rgb.size(); i += 3) {
    ASSERT_EQ(pic.rgb[i], pic.rgb[i + 1]);
    ASSERT_EQ(pic.rgb[i], pic.rgb[i + 2]);
  }
  EXPECT_GT(pic.at(25, 7)[0], 200);
  EXPECT_LT(pic.at(0, 0)[0], 50);

  Image other(16, 16, 0.0f);
  write_fits_u16(dir / "frame_9.fits", other);
  try {
    max_stack(list_image_files(dir));
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame_9.fits"), std::string::npos);
  }
  EXPECT_THROW(list_image_files(scratch("empty")), Error);
  EXPECT_THROW(max_stack({}), Error);
}

}  // namespace
}  // namespace startrail
