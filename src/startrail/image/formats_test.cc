// TIFF, JPEG and PGM/PPM reading, against files made with the libraries themselves.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/test_util.h"
#include "startrail/image/test_writers.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;
using testing_util::as_bytes;
using testing_util::scratch_dir;
using testing_util::TiffSpec;
using testing_util::write_bytes;
using testing_util::write_jpeg;
using testing_util::write_tiff;

// Value of pixel (x, y) in the test patterns: distinct everywhere, marker at (3, 1).
int pattern(int x, int y) { return (x == 3 && y == 1) ? 250 : (x * 11 + y * 17) % 200; }

TEST(TiffIo, Grey8And16Strips) {
  const fs::path dir = scratch_dir();
  const int w = 19, h = 13;
  std::vector<std::uint8_t> g8(w * h);
  std::vector<std::uint16_t> g16(w * h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      g8[y * w + x] = static_cast<std::uint8_t>(pattern(x, y));
      g16[y * w + x] = static_cast<std::uint16_t>(pattern(x, y) * 257 + (x == 0 && y == 0) * 5);
    }
  }
  g16[w * h - 1] = 65535;
  TiffSpec s{w, h};
  s.rows_per_strip = 4;  // several strips, the last one short
  ASSERT_TRUE(write_tiff(dir / "g8.tif", s, g8));
  s.bps = 16;
  s.compression = COMPRESSION_LZW;
  ASSERT_TRUE(write_tiff(dir / "g16.tif", s, as_bytes(g16)));
  EXPECT_EQ(detect_image_format(dir / "g8.tif"), ImageFormat::kTiff);
  Image a = read_image(dir / "g8.tif");
  Image b = read_image(dir / "g16.tif");
  ASSERT_EQ(a.width, w);
  ASSERT_EQ(a.height, h);
  ASSERT_EQ(b.width, w);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      ASSERT_EQ(a.at(x, y), static_cast<float>(g8[y * w + x])) << x << "," << y;
      ASSERT_EQ(b.at(x, y), static_cast<float>(g16[y * w + x])) << x << "," << y;
    }
  }
  EXPECT_EQ(a.at(3, 1), 250.0f);
  EXPECT_EQ(a.info.bit_depth, 8);
  EXPECT_EQ(a.info.saturation, 255.0);
  EXPECT_EQ(b.info.bit_depth, 16);
  EXPECT_EQ(b.info.saturation, 65535.0);
  EXPECT_EQ(b.at(w - 1, h - 1), 65535.0f);
}

TEST(TiffIo, TiledAndPlanarRgbAndAlpha) {
  const fs::path dir = scratch_dir();
  const int w = 37, h = 21;  // not multiples of the 16-pixel tiles
  std::vector<std::uint16_t> grey(w * h);
  for (int i = 0; i < w * h; ++i) grey[i] = static_cast<std::uint16_t>(i * 31);
  TiffSpec t{w, h};
  t.bps = 16;
  t.tile = 16;
  t.compression = COMPRESSION_ADOBE_DEFLATE;
  ASSERT_TRUE(write_tiff(dir / "tiled.tif", t, as_bytes(grey)));
  Image a = read_image(dir / "tiled.tif");
  ASSERT_EQ(a.width, w);
  for (int i = 0; i < w * h; ++i) ASSERT_EQ(a.data[i], grey[i]) << i;

  // RGB contiguous 8-bit: (10, 20, 30) -> 18.15; red -> 76.245.
  std::vector<std::uint8_t> rgb = {10, 20, 30, 255, 0, 0};
  TiffSpec c{2, 1};
  c.spp = 3;
  c.photometric = PHOTOMETRIC_RGB;
  ASSERT_TRUE(write_tiff(dir / "rgb.tif", c, rgb));
  Image b = read_image(dir / "rgb.tif");
  EXPECT_NEAR(b.data[0], 18.15f, 1e-3);
  EXPECT_NEAR(b.data[1], 76.245f, 1e-3);

  // RGBA, planar (separate): planes R, G, B, A.
  std::vector<std::uint8_t> planes = {10, 255, 20, 0, 30, 0, 0, 0};
  c.spp = 4;
  c.planar = PLANARCONFIG_SEPARATE;
  ASSERT_TRUE(write_tiff(dir / "rgba_sep.tif", c, planes));
  Image d = read_image(dir / "rgba_sep.tif");
  EXPECT_NEAR(d.data[0], 18.15f, 1e-3);
  EXPECT_NEAR(d.data[1], 76.245f, 1e-3);

  // Grey + alpha, contiguous.
  std::vector<std::uint8_t> ga = {7, 0, 9, 255};
  TiffSpec g{2, 1};
  g.spp = 2;
  ASSERT_TRUE(write_tiff(dir / "ga.tif", g, ga));
  Image e = read_image(dir / "ga.tif");
  EXPECT_EQ(e.data, (std::vector<float>{7.0f, 9.0f}));
}

TEST(TiffIo, FloatMinIsWhiteAndNan) {
  const fs::path dir = scratch_dir();
  std::vector<float> f = {0.5f, -2.25f, 1e5f, 3.0f};
  TiffSpec s{2, 2};
  s.bps = 32;
  s.sample_format = SAMPLEFORMAT_IEEEFP;
  ASSERT_TRUE(write_tiff(dir / "f.tif", s, as_bytes(f)));
  Image a = read_image(dir / "f.tif");
  EXPECT_EQ(a.data, f);
  EXPECT_EQ(a.info.bit_depth, 32);

  f[2] = std::numeric_limits<float>::infinity();
  ASSERT_TRUE(write_tiff(dir / "inf.tif", s, as_bytes(f)));
  EXPECT_THROW(read_image(dir / "inf.tif"), Error);

  std::vector<std::uint8_t> w = {0, 255, 5, 250};
  TiffSpec m{2, 2};
  m.photometric = PHOTOMETRIC_MINISWHITE;
  ASSERT_TRUE(write_tiff(dir / "mw.tif", m, w));
  Image b = read_image(dir / "mw.tif");
  EXPECT_EQ(b.data, (std::vector<float>{255.0f, 0.0f, 250.0f, 5.0f}));
}

TEST(TiffIo, OrientationTagIsApplied) {
  // Stored 3 x 2 raster: row 0 = 1 2 3, row 1 = 4 5 6.
  const fs::path dir = scratch_dir();
  const std::vector<std::uint8_t> raster = {1, 2, 3, 4, 5, 6};
  auto read_with = [&](int orientation) {
    TiffSpec s{3, 2};
    s.orientation = orientation;
    const fs::path p = dir / ("o" + std::to_string(orientation) + ".tif");
    EXPECT_TRUE(write_tiff(p, s, raster));
    return read_image(p);
  };
  Image o1 = read_with(ORIENTATION_TOPLEFT);
  EXPECT_EQ(o1.data, (std::vector<float>{1, 2, 3, 4, 5, 6}));
  Image o4 = read_with(ORIENTATION_BOTLEFT);  // row 0 is the bottom
  EXPECT_EQ(o4.data, (std::vector<float>{4, 5, 6, 1, 2, 3}));
  Image o2 = read_with(ORIENTATION_TOPRIGHT);  // column 0 is the right
  EXPECT_EQ(o2.data, (std::vector<float>{3, 2, 1, 6, 5, 4}));
  Image o3 = read_with(ORIENTATION_BOTRIGHT);
  EXPECT_EQ(o3.data, (std::vector<float>{6, 5, 4, 3, 2, 1}));
  Image o5 = read_with(ORIENTATION_LEFTTOP);  // transpose: 2 wide, 3 high
  ASSERT_EQ(o5.width, 2);
  ASSERT_EQ(o5.height, 3);
  EXPECT_EQ(o5.data, (std::vector<float>{1, 4, 2, 5, 3, 6}));
  Image o6 = read_with(ORIENTATION_RIGHTTOP);  // row 0 is the right side, column 0 the top
  EXPECT_EQ(o6.data, (std::vector<float>{4, 1, 5, 2, 6, 3}));
  Image o8 = read_with(ORIENTATION_LEFTBOT);  // row 0 is the left side, column 0 the bottom
  EXPECT_EQ(o8.data, (std::vector<float>{3, 6, 2, 5, 1, 4}));
}

TEST(TiffIo, UnsupportedLayoutsAreClearErrors) {
  const fs::path dir = scratch_dir();
  std::vector<std::uint8_t> v = {1, 2, 3, 4};
  TiffSpec s{2, 2};
  s.photometric = PHOTOMETRIC_SEPARATED;  // CMYK-ish
  ASSERT_TRUE(write_tiff(dir / "sep.tif", s, v));
  try {
    read_image(dir / "sep.tif");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("photometric"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sep.tif"), std::string::npos) << e.what();
  }
}

TEST(TiffIo, RealFramesRead) {
  const fs::path real = fs::path(STARTRAIL_SHARED_DIR) / "data" / "real";
  std::vector<fs::path> files;
  std::error_code ec;
  if (fs::is_directory(real, ec)) {
    for (const auto& e : fs::directory_iterator(real)) {
      if (e.path().extension() == ".tiff") files.push_back(e.path());
    }
  }
  if (files.empty()) GTEST_SKIP() << "no real frames in " << real << " (shared data absent)";
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    const auto t0 = std::chrono::steady_clock::now();
    Image img = read_image(f);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(img.width, 1024) << f;
    EXPECT_EQ(img.height, 768) << f;
    EXPECT_EQ(img.info.bit_depth, 16) << f;
    EXPECT_EQ(img.info.saturation, 65535.0) << f;
    // 12-bit data scaled by 16 (README of the data): every value but the saturated 65535 is
    // a multiple of 16 — a check that the 16-bit samples were decoded in the right byte order.
    std::size_t off_grid = 0;
    for (float v : img.data) off_grid += v != 65535.0f && std::fmod(v, 16.0f) != 0.0f;
    EXPECT_EQ(off_grid, 0u) << f;
    RecordProperty("read_ms_" + f.filename().string(), std::to_string(ms));
  }
  // The first (Alt40) frame has saturated pixels.
  Image first = read_image(files.front());
  EXPECT_EQ(*std::max_element(first.data.begin(), first.data.end()), 65535.0f);
}

TEST(JpegIo, GreyConstantAndGradient) {
  const fs::path dir = scratch_dir();
  const int w = 24, h = 16;
  std::vector<std::uint8_t> flat(w * h, 137);
  write_jpeg(dir / "flat.jpg", w, h, 1, flat);
  EXPECT_EQ(detect_image_format(dir / "flat.jpg"), ImageFormat::kJpeg);
  Image a = read_image(dir / "flat.jpg");
  ASSERT_EQ(a.width, w);
  ASSERT_EQ(a.height, h);
  for (float v : a.data) ASSERT_NEAR(v, 137.0f, 1.0f);
  EXPECT_EQ(a.info.bit_depth, 8);
  EXPECT_EQ(a.info.saturation, 255.0);

  // Orientation: a bright 8x8 block (one JPEG block) whose top-left is at (0, 8) — lossy,
  // so compare block means.
  std::vector<std::uint8_t> blk(w * h, 20);
  for (int y = 8; y < 16; ++y) {
    for (int x = 0; x < 8; ++x) blk[y * w + x] = 220;
  }
  write_jpeg(dir / "blk.jpg", w, h, 1, blk, 100);
  Image b = read_image(dir / "blk.jpg");
  EXPECT_NEAR(b.at(3, 11), 220.0f, 3.0f);
  EXPECT_NEAR(b.at(3, 4), 20.0f, 3.0f);
  EXPECT_NEAR(b.at(12, 11), 20.0f, 3.0f);
}

TEST(JpegIo, ColourIsLuma) {
  const fs::path dir = scratch_dir();
  const int w = 16, h = 16;
  std::vector<std::uint8_t> rgb(w * h * 3);
  for (int i = 0; i < w * h; ++i) {
    rgb[3 * i] = 200;
    rgb[3 * i + 1] = 100;
    rgb[3 * i + 2] = 50;
  }
  write_jpeg(dir / "c.jpg", w, h, 3, rgb, 100);
  Image a = read_image(dir / "c.jpg");
  const float y601 = 0.299f * 200 + 0.587f * 100 + 0.114f * 50;  // 124.2
  for (float v : a.data) ASSERT_NEAR(v, y601, 1.5f);
}

TEST(JpegIo, TruncatedIsAnErrorNotGreyPadding) {
  const fs::path dir = scratch_dir();
  std::vector<std::uint8_t> g(32 * 32);
  for (std::size_t i = 0; i < g.size(); ++i) g[i] = static_cast<std::uint8_t>(i * 7);
  write_jpeg(dir / "t.jpg", 32, 32, 1, g);
  auto bytes = std::vector<std::uint8_t>(fs::file_size(dir / "t.jpg"));
  std::ifstream(dir / "t.jpg", std::ios::binary)
      .read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  bytes.resize(bytes.size() * 2 / 3);
  write_bytes(dir / "cut.jpg", bytes);
  try {
    read_image(dir / "cut.jpg");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cut.jpg"), std::string::npos) << e.what();
  }
}

TEST(PnmIo, AsciiAndBinaryGreyAndColour) {
  const fs::path dir = scratch_dir();
  write_bytes(dir / "a.pgm",
              std::string("P2\n# comment\n3 2\n# another\n1000\n0 1 2\n999 1000 7\n"));
  EXPECT_EQ(detect_image_format(dir / "a.pgm"), ImageFormat::kPnm);
  Image a = read_image(dir / "a.pgm");
  ASSERT_EQ(a.width, 3);
  ASSERT_EQ(a.height, 2);
  EXPECT_EQ(a.data, (std::vector<float>{0, 1, 2, 999, 1000, 7}));
  EXPECT_EQ(a.info.saturation, 1000.0);
  EXPECT_EQ(a.info.bit_depth, 10);

  // P5 16-bit big-endian: 0x0102 = 258, 0xFFFF = 65535.
  write_bytes(dir / "b.pgm", std::string("P5 2 1 65535\n\x01\x02\xff\xff", 18));
  Image b = read_image(dir / "b.pgm");
  EXPECT_EQ(b.data, (std::vector<float>{258.0f, 65535.0f}));
  EXPECT_EQ(b.info.bit_depth, 16);

  // P5 8-bit with the marker at (3, 1).
  std::string p5 = "P5\n5 3\n255\n" + std::string(15, '\x0a');
  p5[11 + 1 * 5 + 3] = '\xfa';
  write_bytes(dir / "m.pgm", p5);
  Image m = read_image(dir / "m.pgm");
  EXPECT_EQ(m.at(3, 1), 250.0f);
  EXPECT_EQ(m.at(1, 3 - 2), 10.0f);
  EXPECT_EQ(m.info.bit_depth, 8);

  write_bytes(dir / "c.ppm", std::string("P3 2 1 255 10 20 30 255 0 0"));
  Image c = read_image(dir / "c.ppm");
  EXPECT_NEAR(c.data[0], 18.15f, 1e-3);
  EXPECT_NEAR(c.data[1], 76.245f, 1e-3);
  write_bytes(dir / "d.ppm", std::string("P6 1 1 255\n\x0a\x14\x1e", 14));
  EXPECT_NEAR(read_image(dir / "d.ppm").data[0], 18.15f, 1e-3);
}

TEST(PnmIo, BadFilesAreErrors) {
  const fs::path dir = scratch_dir();
  const std::pair<const char*, std::string> cases[] = {
      {"trunc.pgm", "P5 4 4 255\n\x01\x02"},
      {"ascii_short.pgm", "P2 2 2 255 1 2 3"},
      {"over.pgm", "P2 1 1 10 11"},
      {"zero.pgm", "P5 0 4 255\n"},
      {"huge.pgm", "P5 100000 2 255\n"},
      {"toomany.pgm", "P5 60000 60000 255\n"},
      {"maxval.pgm", "P5 1 1 70000\n\x01"},
      {"bitmap.pbm", "P4 8 1\n\xff"},
      {"junk.pgm", "P2 2 x 255"},
  };
  for (const auto& [name, text] : cases) {
    write_bytes(dir / name, text);
    try {
      read_image(dir / name);
      ADD_FAILURE() << name << ": expected Error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace startrail
