#include "startrail/report/png_bytes.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"

namespace startrail::report {
namespace {

Image decode(const std::string& bytes, const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / name;
  std::ofstream(p, std::ios::binary) << bytes;
  Image img = read_image(p);
  std::filesystem::remove(p);
  return img;
}

TEST(PngBytes, GreyPictureRoundTripsThroughTheImageReader) {
  RgbImage rgb(5, 3);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 5; ++x) {
      std::uint8_t* p = rgb.at(x, y);
      p[0] = p[1] = p[2] = static_cast<std::uint8_t>(10 * x + 100 * y);
    }
  }
  const std::string png = encode_png(rgb);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_EQ(png[25], 0) << "colour type 0 (grey) for a grey picture";
  const Image back = decode(png, "startrail_png_bytes_grey.png");
  ASSERT_EQ(back.width, 5);
  ASSERT_EQ(back.height, 3);
  EXPECT_EQ(back.at(4, 2), 240.0f);
  EXPECT_EQ(back.at(1, 0), 10.0f);
  EXPECT_EQ(encode_png(rgb), png) << "deterministic";
}

TEST(PngBytes, ColourPictureStaysRgb) {
  RgbImage rgb(2, 2);
  rgb.at(1, 1)[0] = 255;
  const std::string png = encode_png(rgb);
  EXPECT_EQ(png[25], 2) << "colour type 2 (RGB)";
  EXPECT_THROW(encode_png(RgbImage()), Error);
}

TEST(PngBytes, ShrinkAveragesBlocks) {
  RgbImage rgb(4, 2);
  const std::uint8_t v[4] = {0, 100, 200, 255};
  for (int x = 0; x < 4; ++x) {
    for (int y = 0; y < 2; ++y) {
      std::uint8_t* p = rgb.at(x, y);
      p[0] = p[1] = p[2] = v[x];
    }
  }
  const RgbImage s = shrink_average(rgb, 2);
  ASSERT_EQ(s.width, 2);
  ASSERT_EQ(s.height, 1);
  EXPECT_EQ(s.at(0, 0)[0], 50);
  EXPECT_EQ(s.at(1, 0)[0], 228);  // (200 + 255) / 2 rounded
  const RgbImage odd = shrink_average(RgbImage(5, 5, 7), 2);
  EXPECT_EQ(odd.width, 3) << "a partial block at the edge is kept";
  EXPECT_EQ(odd.at(2, 2)[0], 7);
}

}  // namespace
}  // namespace startrail::report
