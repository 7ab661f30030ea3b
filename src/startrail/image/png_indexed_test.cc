// The fast palette PNG writer (png_indexed.cc) and the indexed grey render, against
// independent decoders: zlib's inflate (which checks the Adler-32) on the chunks parsed here,
// and libpng through read_image.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/render_png.h"
#include "startrail/image/test_util.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         p[3];
}

struct Decoded {
  std::uint32_t width = 0, height = 0;
  int bit_depth = 0, colour_type = 0;
  std::vector<Rgb> palette;
  std::vector<std::uint8_t> index;  // row-major, filter bytes removed
  std::vector<std::string> chunks;
};

// Chunks parsed (every CRC checked), the IDAT stream inflated by zlib, the rows unfiltered
// (the writer uses filter 0 only; anything else fails the test).
Decoded decode(const std::vector<std::uint8_t>& png) {
  Decoded d;
  static const std::uint8_t kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  EXPECT_EQ(std::memcmp(png.data(), kSig, 8), 0);
  std::vector<std::uint8_t> idat;
  std::size_t p = 8;
  while (p + 12 <= png.size()) {
    const std::uint32_t n = be32(&png[p]);
    const std::string type(reinterpret_cast<const char*>(&png[p + 4]), 4);
    const std::uint8_t* data = &png[p + 8];
    const uLong crc = crc32(crc32(0L, Z_NULL, 0), &png[p + 4], n + 4);
    EXPECT_EQ(crc, be32(data + n)) << type;
    d.chunks.push_back(type);
    if (type == "IHDR") {
      d.width = be32(data);
      d.height = be32(data + 4);
      d.bit_depth = data[8];
      d.colour_type = data[9];
    } else if (type == "PLTE") {
      for (std::uint32_t i = 0; i + 3 <= n; i += 3)
        d.palette.push_back({data[i], data[i + 1], data[i + 2]});
    } else if (type == "IDAT") {
      idat.insert(idat.end(), data, data + n);
    }
    p += 12 + n;
  }
  EXPECT_EQ(p, png.size());
  std::vector<std::uint8_t> raw(static_cast<std::size_t>(d.height) * (d.width + 1) + 1);
  uLongf raw_len = raw.size();
  EXPECT_EQ(uncompress(raw.data(), &raw_len, idat.data(), idat.size()), Z_OK);
  EXPECT_EQ(raw_len, static_cast<uLongf>(d.height) * (d.width + 1));
  for (std::uint32_t y = 0; y < d.height; ++y) {
    const std::uint8_t* row = raw.data() + static_cast<std::size_t>(y) * (d.width + 1);
    EXPECT_EQ(row[0], 0) << "row " << y << " filter";
    d.index.insert(d.index.end(), row + 1, row + 1 + d.width);
  }
  return d;
}

IndexedImage random_picture(int w, int h, std::uint32_t seed, int distinct, bool skewed) {
  IndexedImage img(w, h);
  for (int i = 0; i < 256; ++i) img.palette.push_back({static_cast<std::uint8_t>(i), 0, 255});
  for (auto& v : img.index) {
    seed = seed * 1664525u + 1013904223u;
    const std::uint32_t r = seed >> 8;
    // skewed: value k with probability ~2^-(k+1) (deep Huffman trees, past the length limit)
    v = skewed ? static_cast<std::uint8_t>(std::min(distinct - 1, std::countr_zero(r | (1u << 23))))
               : static_cast<std::uint8_t>(r % static_cast<std::uint32_t>(distinct));
  }
  return img;
}

TEST(PngIndexed, DecodesToTheSamePixelsAndPalette) {
  struct Case {
    int w, h, distinct;
    bool skewed;
  };
  // 1 pixel; odd widths (pairs and a tail); one value only; all 256 values uniformly (no
  // compression possible); a 2^-k distribution over 24 values (optimal codes deeper than
  // the 12-bit limit); a picture big enough for the sampled histogram (> 2^18 pixels).
  const Case cases[] = {{1, 1, 1, false},    {3, 2, 4, false},    {257, 131, 1, false},
                        {33, 7, 256, false}, {1024, 5, 24, true}, {640, 512, 256, false},
                        {700, 450, 24, true}};
  std::uint32_t seed = 1;
  for (const Case& c : cases) {
    const IndexedImage img = random_picture(c.w, c.h, seed++, c.distinct, c.skewed);
    const std::vector<std::uint8_t> png = encode_png_indexed(img);
    const Decoded d = decode(png);
    ASSERT_EQ(d.width, static_cast<std::uint32_t>(c.w));
    ASSERT_EQ(d.height, static_cast<std::uint32_t>(c.h));
    EXPECT_EQ(d.bit_depth, 8);
    EXPECT_EQ(d.colour_type, 3);
    EXPECT_EQ(d.chunks, (std::vector<std::string>{"IHDR", "PLTE", "IDAT", "IEND"}));
    ASSERT_EQ(d.palette.size(), 256u);
    for (std::size_t i = 0; i < 256; ++i) EXPECT_EQ(d.palette[i].r, i);
    EXPECT_TRUE(std::equal(d.index.begin(), d.index.end(), img.index.begin(), img.index.end()))
        << c.w << "x" << c.h;
    if (c.distinct == 1 && c.w * c.h > 1000) {
      EXPECT_LT(png.size(), 0.2 * c.w * c.h);
    }
    if (c.skewed && c.w * c.h > 100000) {
      EXPECT_LT(png.size(), 0.4 * c.w * c.h) << "≈ 2 bits a pixel";
    }
  }
}

TEST(PngIndexed, LibpngReadsWhatWasWritten) {
  const fs::path dir = testing_util::scratch_dir();
  IndexedImage img(5, 3, 0);
  img.palette = {{0, 0, 0}, {255, 255, 255}, {255, 0, 0}};
  img.at(1, 1) = 1;
  img.at(4, 2) = 2;
  img.at(0, 2) = 7;  // beyond the palette: black (the file's palette has 256 entries)
  write_png_indexed(dir / "p.png", img);
  const Image back = read_image(dir / "p.png");  // libpng: palette expanded, grey as luma
  ASSERT_EQ(back.width, 5);
  ASSERT_EQ(back.height, 3);
  EXPECT_NEAR(back.at(1, 1), 255.0f, 1e-3);
  EXPECT_NEAR(back.at(4, 2), 0.299f * 255, 1e-3);
  EXPECT_NEAR(back.at(0, 2), 0.0f, 1e-3);
  EXPECT_NEAR(back.at(3, 0), 0.0f, 1e-3);
  EXPECT_THROW(write_png_indexed(dir / "e.png", IndexedImage()), Error);
  IndexedImage big_palette(2, 2, 0);
  big_palette.palette.resize(257);
  EXPECT_THROW(encode_png_indexed(big_palette), Error);
  EXPECT_FALSE(fs::exists(dir / "e.png"));
}

TEST(PngIndexed, ColourIndexAddsEachColourOnce) {
  IndexedImage img(2, 2, 0);
  const std::uint8_t red = img.colour_index(kRed);
  EXPECT_EQ(img.colour_index(kGreen), red + 1);
  EXPECT_EQ(img.colour_index(kRed), red);
  img.palette.resize(256);
  EXPECT_THROW(img.colour_index(Rgb{1, 2, 3}), Error);
}

// Grey level of each pixel in render_grey_indexed vs render_grey (the per-pixel definition
// with exact percentiles), on a small image (every pixel sampled: exact ends) and on a
// 1024² star field (the sky level from sampled rows, the star end exact).
TEST(PngIndexed, IndexedGreyMatchesRenderGrey) {
  std::uint32_t seed = 3;
  auto uniform = [&] {
    seed = seed * 1664525u + 1013904223u;
    return static_cast<double>(seed >> 8) / 16777216.0;
  };
  for (int size : {200, 1024}) {
    Image img(size, size);
    for (float& v : img.data) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += uniform();
      v = static_cast<float>(std::round(100.0 + 10.0 * (s - 2.0)));  // sky 100, σ ≈ 5.8
    }
    for (int k = 0; k < size / 10; ++k) {  // stars, peaks 200–20,000 ADU
      const int cx = 5 + static_cast<int>(uniform() * (size - 10));
      const int cy = 5 + static_cast<int>(uniform() * (size - 10));
      const double peak = 200 * std::pow(100.0, uniform());
      for (int dy = -4; dy <= 4; ++dy)
        for (int dx = -4; dx <= 4; ++dx)
          img.at(cx + dx, cy + dy) +=
              static_cast<float>(std::round(peak * std::exp(-0.5 * (dx * dx + dy * dy) / 1.44)));
    }
    for (Stretch st : {Stretch::kAsinh, Stretch::kLinear}) {
      StretchOptions o;
      o.stretch = st;
      const RgbImage ref = render_grey(img, o);
      const IndexedImage pic = render_grey_indexed(img, o);
      ASSERT_EQ(pic.palette.size(), static_cast<std::size_t>(kGreyRampLevels));
      EXPECT_EQ(pic.palette.front().r, 0);
      EXPECT_EQ(pic.palette.back().r, 255);
      // The white point is the exact percentile: every pixel at or above it is white, and
      // none well below it.
      const float lo = image_percentile(img, o.low_percentile);
      const float hi = image_percentile(img, o.high_percentile);
      std::map<int, int> diff;
      int white_wrong = 0;
      for (std::size_t i = 0; i < img.data.size(); ++i) {
        const int g = pic.palette[pic.index[i]].g;
        ++diff[g - ref.rgb[3 * i]];
        const bool top = pic.index[i] == kGreyRampLevels - 1;
        if (img.data[i] >= hi && !top) ++white_wrong;
        if (img.data[i] <= lo + 0.9f * (hi - lo) && top) ++white_wrong;
      }
      // A ramp level is 255/247 ≈ 1.03 grey values: within ±1 of the reference, but for
      // the sampled sky level (a star field's median, to a small part of σ).
      int far = 0;
      for (auto [d, n] : diff)
        if (std::abs(d) > 1) far += n;
      EXPECT_LT(far, static_cast<int>(img.data.size() / 100)) << size;
      EXPECT_EQ(white_wrong, 0) << size;
    }
  }
}

TEST(PngIndexed, IndexedGreyEdgeCases) {
  Image flat(50, 50, 100.0f);
  flat.at(20, 30) = 5000.0f;
  IndexedImage r = render_grey_indexed(flat);
  EXPECT_EQ(r.at(20, 30), kGreyRampLevels - 1);
  EXPECT_EQ(r.at(0, 0), 0);
  Image odd(7, 1);
  odd.data = {NAN, INFINITY, 1, 2, 3, 4, 5};  // finite pixels: black at 3, white at 5
  r = render_grey_indexed(odd);
  EXPECT_EQ(r.at(0, 0), 0);                    // NaN black
  EXPECT_EQ(r.at(1, 0), kGreyRampLevels - 1);  // +inf white
  EXPECT_EQ(r.at(2, 0), 0);
  EXPECT_GT(r.at(5, 0), 0);
  EXPECT_EQ(r.at(6, 0), kGreyRampLevels - 1);
  EXPECT_THROW(render_grey_indexed(Image()), Error);
  Image all_nan(4, 4, NAN);
  r = render_grey_indexed(all_nan);
  for (auto v : r.index) EXPECT_EQ(v, 0);
}

TEST(PngIndexed, MarkersLandWherePixelCoordinatesSay) {
  IndexedImage img(40, 30, 0);
  draw_cross(img, 10, 5, 3, 7);
  EXPECT_EQ(img.at(10, 5), 7);
  EXPECT_EQ(img.at(13, 5), 7);
  EXPECT_EQ(img.at(10, 2), 7);
  EXPECT_EQ(img.at(11, 6), 0);
  draw_circle(img, 25, 15, 5, 9);
  EXPECT_EQ(img.at(30, 15), 9);
  EXPECT_EQ(img.at(25, 10), 9);
  EXPECT_EQ(img.at(25, 15), 0);
  int lit = 0;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x)
      if (img.at(x, y) == 9) {
        ++lit;
        EXPECT_NEAR(std::hypot(x - 25, y - 15), 5.0, 0.75) << x << "," << y;
      }
  EXPECT_GT(lit, 20);
  draw_x(img, 5, 20, 2, 4);
  EXPECT_EQ(img.at(7, 22), 4);
  EXPECT_EQ(img.at(3, 18), 4);
  draw_line(img, 0, 29, 39, 29, 3);
  EXPECT_EQ(img.at(20, 29), 3);
  draw_circle(img, -100, 1e12, 1e9, 1);  // clipped, not a crash
  draw_line(img, -1e300, 0, 1e300, 5, 1);
  draw_cross(img, NAN, 3, 4, 1);
  draw_pixel(img, 40, 30, 1);
}

}  // namespace
}  // namespace startrail
