// Differential proof of the direct PNG decoder: every file is decoded both ways (direct, and
// libpng forced) and must give the same pixels bit for bit, bit depth and saturation; where
// the direct decoder declines, read_png must give exactly libpng's answer.
#include "startrail/image/png_direct.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <random>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"
#include "startrail/image/png_test_util.h"

// Its own namespace: fits_direct_test.cc has helpers of the same names (unity builds).
namespace startrail::png_direct_test {
namespace {
namespace fs = std::filesystem;
using testing_util::encode_png;
using testing_util::insert_png_chunk;
using testing_util::PngSpec;
using testing_util::refresh_png_crcs;

enum class Direct { kRead, kDeclined };

bool same_image(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height && a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), 4 * a.data.size()) == 0 &&
         a.info.bit_depth == b.info.bit_depth &&
         std::memcmp(&a.info.saturation, &b.info.saturation, sizeof(double)) == 0;
}

// Both decoders on `bytes`; a failure if the direct one takes a file libpng refuses or
// decodes differently, or if read_png's answer is not libpng's.
Direct expect_same(const std::vector<std::uint8_t>& bytes) {
  Image direct;
  const bool took = detail::read_png_direct(bytes, direct);
  Image ref;
  std::string ref_error;
  try {
    ref = detail::read_png_libpng("t.png", bytes);
  } catch (const Error& e) {
    ref_error = e.what();
  }
  if (!took) {
    EXPECT_TRUE(direct.data.empty());  // untouched
    std::string error;
    Image via;
    try {
      via = detail::read_png("t.png", bytes);
    } catch (const Error& e) {
      error = e.what();
    }
    EXPECT_EQ(error, ref_error);
    if (ref_error.empty()) {
      EXPECT_TRUE(same_image(via, ref));
    }
    return Direct::kDeclined;
  }
  EXPECT_EQ(ref_error, "") << "the direct decoder took a file libpng refuses";
  EXPECT_TRUE(same_image(direct, ref)) << "the two decoders disagree";
  return Direct::kRead;
}

std::vector<std::uint8_t> random_samples(const PngSpec& s, std::uint32_t seed, bool smooth) {
  const int channels = s.colour_type == PNG_COLOR_TYPE_GRAY         ? 1
                       : s.colour_type == PNG_COLOR_TYPE_GRAY_ALPHA ? 2
                       : s.colour_type == PNG_COLOR_TYPE_RGB        ? 3
                       : s.colour_type == PNG_COLOR_TYPE_RGBA       ? 4
                                                                    : 1;
  const std::size_t n = std::size_t{s.width} * s.height * channels;
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> out(n * (s.bit_depth == 16 ? 2 : 1));
  for (std::size_t i = 0; i < n; ++i) {
    // Smooth content makes libpng's adaptive filtering choose every filter type.
    const std::size_t x = (i / channels) % s.width, y = (i / channels) / s.width;
    const unsigned v = smooth ? static_cast<unsigned>(x * 37 + y * 11 + (rng() & 7))
                              : static_cast<unsigned>(rng());
    if (s.bit_depth == 16) {
      const auto u = static_cast<std::uint16_t>(smooth ? v * 97 : v);
      std::memcpy(out.data() + 2 * i, &u, 2);
    } else {
      out[i] = static_cast<std::uint8_t>(v);
    }
  }
  return out;
}

TEST(PngDirect, EveryLayoutAndFilterDecodesAsLibpng) {
  int read = 0;
  for (int colour :
       {PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB, PNG_COLOR_TYPE_RGBA})
    for (int depth : {8, 16})
      for (int filters : {PNG_FILTER_NONE, PNG_FILTER_SUB, PNG_FILTER_UP, PNG_FILTER_AVG,
                          PNG_FILTER_PAETH, PNG_ALL_FILTERS})
        for (std::uint32_t w : {1u, 7u, 33u})
          for (bool smooth : {false, true}) {
            PngSpec s;
            s.width = w;
            s.height = 5;
            s.bit_depth = depth;
            s.colour_type = colour;
            s.filters = filters;
            const auto bytes = encode_png(s, random_samples(s, w * 7 + depth, smooth));
            ASSERT_FALSE(bytes.empty());
            SCOPED_TRACE(testing::Message() << "colour " << colour << " depth " << depth
                                            << " filters " << filters << " width " << w);
            read += expect_same(bytes) == Direct::kRead;
          }
  EXPECT_EQ(read, 4 * 2 * 6 * 3 * 2);  // it took every one
}

TEST(PngDirect, StreamSplitOverManyIdatChunksAndEmptyOnes) {
  PngSpec s;
  s.width = 64;
  s.height = 40;
  s.colour_type = PNG_COLOR_TYPE_RGB;
  s.idat_size = 97;  // dozens of IDAT chunks
  auto bytes = encode_png(s, random_samples(s, 3, true));
  EXPECT_EQ(expect_same(bytes), Direct::kRead);
  // An empty IDAT chunk inside the run (the first IDAT starts after IHDR at 8 + 25 bytes).
  auto with_empty = bytes;
  insert_png_chunk(with_empty, 8 + 25, "IDAT", {});
  EXPECT_EQ(expect_same(with_empty), Direct::kRead);
  // Ancillary chunks before and after the image data are skipped.
  auto with_text = bytes;
  insert_png_chunk(with_text, 8 + 25, "tEXt", {'k', 0, 'v'});
  insert_png_chunk(with_text, with_text.size() - 12, "zzZz", {1, 2, 3});
  EXPECT_EQ(expect_same(with_text), Direct::kRead);
}

TEST(PngDirect, DeclinesWhatItDoesNotHandleAndLibpngAnswers) {
  PngSpec s;
  s.width = 16;
  s.height = 8;
  const auto grey = encode_png(s, random_samples(s, 1, false));
  ASSERT_EQ(expect_same(grey), Direct::kRead);

  auto declined = [&](std::vector<std::uint8_t> b, const char* what) {
    SCOPED_TRACE(what);
    EXPECT_EQ(expect_same(b), Direct::kDeclined);
  };
  PngSpec pal = s;
  pal.colour_type = PNG_COLOR_TYPE_PALETTE;
  declined(encode_png(pal, random_samples(pal, 2, false)), "palette");
  PngSpec low = s;
  low.bit_depth = 4;
  declined(encode_png(low, std::vector<std::uint8_t>(64, 0x5a)), "4-bit grey");
  PngSpec inter = s;
  inter.interlaced = true;
  declined(encode_png(inter, random_samples(inter, 3, false)), "interlaced");

  auto bad_crc = grey;
  bad_crc[8 + 25 + 10] ^= 1;  // a byte of the first IDAT's data
  declined(bad_crc, "IDAT CRC wrong");
  declined({grey.begin(), grey.end() - 12}, "no IEND");
  declined({grey.begin(), grey.begin() + static_cast<std::ptrdiff_t>(grey.size() / 2)},
           "truncated");
  auto critical = grey;
  insert_png_chunk(critical, 8 + 25, "ABCD", {1});
  declined(critical, "unknown critical chunk");
  auto split = grey;  // an ancillary chunk interrupting the IDAT run
  PngSpec many = s;
  many.idat_size = 20;
  split = encode_png(many, random_samples(many, 1, false));
  insert_png_chunk(split, 8 + 25 + 20 + 12, "tEXt", {'k', 0, 'v'});
  declined(split, "IDAT run interrupted");
  auto garbage = grey;  // bytes after the zlib stream, inside the last IDAT
  garbage.insert(garbage.end() - 12, {0, 1, 2});
  // the IDAT's length grows by 3: patch it, then the CRCs
  std::size_t pos = 8;
  std::size_t last_idat = 0;
  while (pos + 12 <= garbage.size() - 12 - 3) {
    const std::uint32_t len = (std::uint32_t{garbage[pos]} << 24) |
                              (std::uint32_t{garbage[pos + 1]} << 16) |
                              (std::uint32_t{garbage[pos + 2]} << 8) | garbage[pos + 3];
    if (std::memcmp(&garbage[pos + 4], "IDAT", 4) == 0) last_idat = pos;
    pos += len + 12;
  }
  garbage[last_idat + 3] = static_cast<std::uint8_t>(garbage[last_idat + 3] + 3);
  refresh_png_crcs(garbage);
  declined(garbage, "data after the zlib stream");
}

TEST(PngDirect, BadFilterByteWithValidChecksumsIsDeclined) {
  PngSpec s;
  s.width = 8;
  s.height = 4;
  s.level = 0;  // stored blocks: the filter bytes are visible in the file
  s.filters = PNG_FILTER_NONE;
  auto b = encode_png(s, std::vector<std::uint8_t>(32, 9));
  // IDAT data: 2-byte zlib header, then a stored block header (5 bytes), then row 0.
  const std::size_t row0 = 8 + 25 + 8 + 2 + 5;
  ASSERT_EQ(b[row0], 0);  // filter None
  b[row0] = 7;            // no such filter
  // The Adler-32 at the end of the stream covers the raw bytes: recompute it too.
  const std::size_t adler_at = b.size() - 12 - 4 - 4;
  const auto adler = static_cast<std::uint32_t>(adler32(0, &b[row0], 4 * 9));
  for (int k = 0; k < 4; ++k) b[adler_at + k] = static_cast<std::uint8_t>(adler >> (24 - 8 * k));
  refresh_png_crcs(b);
  EXPECT_EQ(expect_same(b), Direct::kDeclined);
  EXPECT_THROW(detail::read_png_libpng("t.png", b), Error);
}

// Seeded mutations of IHDR fields, filter bytes and compressed bytes with the CRCs made
// right again, so that they reach the decoders' later checks: whatever the direct decoder
// takes, libpng decodes identically.
TEST(PngDirect, MutatedFilesWithValidCrcsNeverDisagree) {
  PngSpec s;
  s.width = 24;
  s.height = 12;
  s.colour_type = PNG_COLOR_TYPE_RGB;
  s.level = 1;
  s.idat_size = 200;
  const auto base = encode_png(s, random_samples(s, 5, true));
  std::mt19937 rng(2026);
  int read = 0, declined = 0;
  for (int i = 0; i < 1500; ++i) {
    auto b = base;
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = i % 3 == 0 ? 16 + rng() % 13  // IHDR's fields
                                        : 33 + rng() % (b.size() - 33 - 12);
      b[at] = static_cast<std::uint8_t>(rng() % 4 == 0 ? rng() : b[at] ^ (1u << (rng() % 8)));
    }
    refresh_png_crcs(b);
    SCOPED_TRACE(i);
    (expect_same(b) == Direct::kRead ? read : declined)++;
    if (HasFailure()) break;
  }
  EXPECT_GT(read, 10);  // the mutations reach the direct path, both ways
  EXPECT_GT(declined, 100);
}

TEST(PngDirect, ForeignRgbFramesFromAnotherGenerator) {
  const fs::path d = fs::path(STARTRAIL_SHARED_DIR) / "data" / "lost";
  if (!fs::exists(d / "lost_0.png")) GTEST_SKIP() << "no frames in " << d.string();
  for (const char* name : {"lost_0.png", "lost_1.png"}) {
    std::ifstream f(d / name, std::ios::binary);
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), {});
    SCOPED_TRACE(name);
    EXPECT_EQ(expect_same(bytes), Direct::kRead);
  }
}

// The colour conversion looks its products up in tables; every one of the 2^24 8-bit RGB
// triples must give exactly the float of luma601 (what the JPEG, TIFF and PNM readers
// compute), or a colour PNG would read differently from the same picture in another format.
TEST(PngDirect, EightBitColourIsExactlyLuma601ForEveryTriple) {
  std::vector<std::uint8_t> row(3 * 256);
  std::vector<float> grey(256);
  long mismatches = 0;
  for (int r = 0; r < 256; ++r)
    for (int g = 0; g < 256; ++g) {
      for (int b = 0; b < 256; ++b) {
        row[3 * b] = static_cast<std::uint8_t>(r);
        row[3 * b + 1] = static_cast<std::uint8_t>(g);
        row[3 * b + 2] = static_cast<std::uint8_t>(b);
      }
      detail::convert_png_row(row.data(), 3, true, 8, true, 256, grey.data());
      for (int b = 0; b < 256; ++b) {
        const float want =
            detail::luma601(static_cast<float>(r), static_cast<float>(g), static_cast<float>(b));
        mismatches += std::memcmp(&grey[b], &want, sizeof want) != 0;
      }
    }
  EXPECT_EQ(mismatches, 0);
}

}  // namespace
}  // namespace startrail::png_direct_test
