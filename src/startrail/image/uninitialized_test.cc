// Image's pixel storage is not zeroed by resize() or Image(w, h, kUninitialized): what stays
// zeroed, and that every reader writes every pixel. The readers are checked on memory
// poisoned with NaN just before: freed heap chunks of the image's size filled with NaN are
// what the reader's allocation most likely gets back, so a pixel it forgot shows up as NaN
// (or as a value different from the first read).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "startrail/image/image.h"
#include "startrail/image/image_io.h"
#include "startrail/image/test_util.h"
#include "startrail/image/test_writers.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;

TEST(ImageStorage, ZeroedUnlessAskedNotToBe) {
  const Image zero(7, 5);
  EXPECT_EQ(zero.data, std::vector<float>(35, 0.0f));
  const Image filled(7, 5, 2.5f);
  EXPECT_EQ(filled.data, std::vector<float>(35, 2.5f));
  Image raw(7, 5, kUninitialized);
  EXPECT_EQ(raw.width, 7);
  EXPECT_EQ(raw.height, 5);
  EXPECT_EQ(raw.data.size(), 35u);
  raw.data.assign(raw.data.size(), 0.0f);  // the documented way to clear
  EXPECT_EQ(raw.data, zero.data);
  EXPECT_FALSE(raw.data == std::vector<float>(34, 0.0f));
  const Image copy = filled;  // copies keep the values
  EXPECT_EQ(copy.data, filled.data);
}

void poison_heap(std::size_t floats) {
  std::vector<std::vector<float>> chunks;
  for (int i = 0; i < 64; ++i) chunks.emplace_back(floats, NAN);
}

void expect_reads_every_pixel(const fs::path& file) {
  const Image first = read_image(file);
  ASSERT_FALSE(first.empty()) << file;
  for (int trial = 0; trial < 3; ++trial) {
    poison_heap(first.data.size());
    const Image again = read_image(file);
    ASSERT_EQ(again.data.size(), first.data.size());
    int nan = 0, differ = 0;
    for (std::size_t i = 0; i < first.data.size(); ++i) {
      nan += std::isnan(again.data[i]);
      differ += again.data[i] != first.data[i];
    }
    EXPECT_EQ(nan, 0) << file;
    EXPECT_EQ(differ, 0) << file;
  }
}

TEST(ImageStorage, EveryReaderWritesEveryPixel) {
  const fs::path dir = testing_util::scratch_dir();
  constexpr int kW = 40, kH = 24;  // not a multiple of the 16-px TIFF tiles
  Image img(kW, kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) img.at(x, y) = static_cast<float>(100 + 7 * x + 31 * y);
  write_fits_u16(dir / "a.fits", img);
  write_png(dir / "a16.png", img, 16);
  write_png(dir / "a8.png", img, 8, 0.25);
  std::vector<std::uint16_t> grey16(img.data.begin(), img.data.end());
  std::vector<std::uint8_t> rgb8(3 * kW * kH);
  for (std::size_t i = 0; i < rgb8.size(); ++i) rgb8[i] = static_cast<std::uint8_t>(i * 37);
  testing_util::TiffSpec strips{.width = kW, .height = kH, .bps = 16, .rows_per_strip = 5};
  ASSERT_TRUE(
      testing_util::write_tiff(dir / "strips.tiff", strips, testing_util::as_bytes(grey16)));
  testing_util::TiffSpec tiles{.width = kW, .height = kH, .bps = 16, .tile = 16};
  ASSERT_TRUE(testing_util::write_tiff(dir / "tiles.tiff", tiles, testing_util::as_bytes(grey16)));
  testing_util::TiffSpec rgb{.width = kW, .height = kH, .spp = 3, .photometric = PHOTOMETRIC_RGB};
  ASSERT_TRUE(testing_util::write_tiff(dir / "rgb.tiff", rgb, rgb8));
  testing_util::write_jpeg(dir / "a.jpg", kW, kH, 3, rgb8);
  std::string pgm = "P5 " + std::to_string(kW) + " " + std::to_string(kH) + " 255\n";
  std::string ppm = "P6 " + std::to_string(kW) + " " + std::to_string(kH) + " 255\n";
  for (int i = 0; i < kW * kH; ++i) pgm += static_cast<char>(i % 251);
  ppm.append(rgb8.begin(), rgb8.end());
  testing_util::write_bytes(dir / "a.pgm", pgm);
  testing_util::write_bytes(dir / "a.ppm", ppm);
  for (const char* name : {"a.fits", "a16.png", "a8.png", "strips.tiff", "tiles.tiff", "rgb.tiff",
                           "a.jpg", "a.pgm", "a.ppm"})
    expect_reads_every_pixel(dir / name);
  EXPECT_EQ(read_image(dir / "a.fits").data, img.data);
}

}  // namespace
}  // namespace startrail
