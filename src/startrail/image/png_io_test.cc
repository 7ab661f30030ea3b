#include <gtest/gtest.h>
#include <png.h>

#include <cmath>
#include <limits>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/render_png.h"
#include "startrail/image/test_util.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;
using testing_util::scratch_dir;

// 8-bit PNG written with libpng's simplified API (independent of our writer).
void write_simple_png(const fs::path& path, int w, int h, png_uint_32 format,
                      const std::vector<std::uint8_t>& pixels,
                      const std::vector<std::uint8_t>* colormap = nullptr, int colors = 0) {
  png_image img{};
  img.version = PNG_IMAGE_VERSION;
  img.width = static_cast<png_uint_32>(w);
  img.height = static_cast<png_uint_32>(h);
  img.format = format;
  img.colormap_entries = static_cast<png_uint_32>(colors);
  ASSERT_TRUE(png_image_write_to_file(&img, path.c_str(), 0, pixels.data(), 0,
                                      colormap ? colormap->data() : nullptr))
      << img.message;
}

TEST(PngIo, Grey8And16RoundTripExactly) {
  const fs::path dir = scratch_dir();
  Image img(5, 3);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 5; ++x) img.at(x, y) = static_cast<float>(x * 50 + y * 3);
  }
  img.at(3, 1) = 255.0f;
  write_png(dir / "g8.png", img, 8);
  EXPECT_EQ(detect_image_format(dir / "g8.png"), ImageFormat::kPng);
  Image a = read_image(dir / "g8.png");
  ASSERT_EQ(a.width, 5);
  ASSERT_EQ(a.height, 3);
  EXPECT_EQ(a.data, img.data);
  EXPECT_EQ(a.info.bit_depth, 8);
  EXPECT_EQ(a.info.saturation, 255.0);
  EXPECT_EQ(a.at(3, 1), 255.0f);

  Image big(4, 2);
  big.data = {0, 1, 256, 65535, 32768, 12345, 4095, 65534};
  write_png(dir / "g16.png", big, 16);
  Image b = read_image(dir / "g16.png");
  EXPECT_EQ(b.data, big.data);
  EXPECT_EQ(b.info.bit_depth, 16);
  EXPECT_EQ(b.info.saturation, 65535.0);
}

TEST(PngIo, WriterScalesRoundsAndClamps) {
  const fs::path dir = scratch_dir();
  Image img(4, 1);
  img.data = {-1.0f, 10.0f, 100.3f, 1000.0f};
  write_png(dir / "s.png", img, 8, 0.5);
  Image b = read_image(dir / "s.png");
  EXPECT_EQ(b.data, (std::vector<float>{0.0f, 5.0f, 50.0f, 255.0f}));
  EXPECT_THROW(write_png(dir / "x.png", img, 12), Error);
  Image nan = img;
  nan.data[2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(write_png(dir / "n.png", nan, 8), Error);
  EXPECT_FALSE(fs::exists(dir / "n.png"));
}

TEST(PngIo, RgbConvertsToBt601Luma) {
  const fs::path dir = scratch_dir();
  // Pure red, green, blue, white, and (10, 20, 30).
  std::vector<std::uint8_t> rgb = {255, 0, 0, 0, 255, 0, 0, 0, 255, 255, 255, 255, 10, 20, 30};
  write_simple_png(dir / "rgb.png", 5, 1, PNG_FORMAT_RGB, rgb);
  Image img = read_image(dir / "rgb.png");
  ASSERT_EQ(img.width, 5);
  EXPECT_NEAR(img.data[0], 0.299f * 255, 1e-3);
  EXPECT_NEAR(img.data[1], 0.587f * 255, 1e-3);
  EXPECT_NEAR(img.data[2], 0.114f * 255, 1e-3);
  EXPECT_NEAR(img.data[3], 255.0f, 1e-3);
  EXPECT_NEAR(img.data[4], 0.299 * 10 + 0.587 * 20 + 0.114 * 30, 1e-3);  // 18.15
}

TEST(PngIo, AlphaIsDroppedAndPaletteExpanded) {
  const fs::path dir = scratch_dir();
  std::vector<std::uint8_t> rgba = {100, 100, 100, 0, 200, 200, 200, 255};
  write_simple_png(dir / "rgba.png", 2, 1, PNG_FORMAT_RGBA, rgba);
  Image a = read_image(dir / "rgba.png");
  EXPECT_NEAR(a.data[0], 100.0f, 1e-3);  // alpha 0 does not darken
  EXPECT_NEAR(a.data[1], 200.0f, 1e-3);

  std::vector<std::uint8_t> cmap = {0, 0, 0, 255, 0, 0, 10, 20, 30};
  std::vector<std::uint8_t> idx = {0, 1, 2, 1};
  write_simple_png(dir / "pal.png", 2, 2, PNG_FORMAT_RGB_COLORMAP, idx, &cmap, 3);
  Image p = read_image(dir / "pal.png");
  ASSERT_EQ(p.width, 2);
  EXPECT_NEAR(p.data[0], 0.0f, 1e-3);
  EXPECT_NEAR(p.data[1], 0.299f * 255, 1e-3);
  EXPECT_NEAR(p.data[2], 18.15f, 1e-3);
  EXPECT_NEAR(p.data[3], 0.299f * 255, 1e-3);
}

TEST(PngIo, OrientationMarkerSurvives) {
  const fs::path dir = scratch_dir();
  Image img(6, 4, 3.0f);
  img.at(3, 1) = 200.0f;
  write_png(dir / "m.png", img, 16);
  Image back = read_image(dir / "m.png");
  EXPECT_EQ(back.at(3, 1), 200.0f);
  EXPECT_EQ(back.at(3, 2), 3.0f);
  EXPECT_EQ(back.at(2, 1), 3.0f);
}

TEST(PngIo, RgbWriterWritesWhatWeRead) {
  const fs::path dir = scratch_dir();
  RgbImage rgb(3, 2);
  draw_pixel(rgb, 1, 1, Rgb{10, 20, 30});
  draw_pixel(rgb, 0, 0, kWhite);
  write_png_rgb(dir / "o.png", rgb);
  Image g = read_image(dir / "o.png");
  EXPECT_NEAR(g.at(1, 1), 18.15f, 1e-3);
  EXPECT_NEAR(g.at(0, 0), 255.0f, 1e-3);
  EXPECT_NEAR(g.at(2, 1), 0.0f, 1e-3);
  EXPECT_THROW(write_png_rgb(dir / "bad.png", RgbImage()), Error);
}

}  // namespace
}  // namespace startrail
