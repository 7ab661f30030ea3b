// Differential proof of the direct TIFF reader: every file is read both ways (direct and
// through libtiff, forced) and must give the same pixels bit for bit, bit depth and
// saturation, or the same Error; the direct reader may decline (then read_tiff uses libtiff).
#include "startrail/image/tiff_direct.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"
#include "startrail/image/test_util.h"
#include "startrail/image/test_writers.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;
using testing_util::scratch_dir;
using testing_util::TiffSpec;
using testing_util::write_tiff;

enum class TiffRead { kRead, kSameError, kDeclined };

TiffRead expect_same_bytes(const fs::path& path, const std::vector<std::uint8_t>& bytes) {
  Image direct;
  bool took = false;
  std::string direct_error, ref_error;
  try {
    took = detail::read_tiff_direct(path, bytes.data(), bytes.size(), direct);
  } catch (const Error& e) {
    direct_error = e.what();
  }
  Image ref;
  try {
    ref = detail::read_tiff_libtiff(path, bytes.data(), bytes.size());
  } catch (const Error& e) {
    ref_error = e.what();
  }
  if (!direct_error.empty()) {
    EXPECT_EQ(direct_error, ref_error);
    return TiffRead::kSameError;
  }
  if (!took) {
    EXPECT_TRUE(direct.data.empty());  // untouched
    return TiffRead::kDeclined;
  }
  EXPECT_EQ(ref_error, "") << "the direct reader read a file libtiff refuses";
  if (!ref_error.empty()) return TiffRead::kRead;
  EXPECT_EQ(direct.width, ref.width);
  EXPECT_EQ(direct.height, ref.height);
  EXPECT_EQ(direct.data.size(), ref.data.size());
  if (direct.data.size() == ref.data.size()) {
    EXPECT_EQ(std::memcmp(direct.data.data(), ref.data.data(), 4 * ref.data.size()), 0)
        << "pixels differ";
  }
  EXPECT_EQ(direct.info.bit_depth, ref.info.bit_depth);
  EXPECT_EQ(std::memcmp(&direct.info.saturation, &ref.info.saturation, sizeof(double)), 0)
      << direct.info.saturation << " vs " << ref.info.saturation;
  return TiffRead::kRead;
}

TiffRead expect_same_tiff(const fs::path& path) {
  SCOPED_TRACE(path.string());
  return expect_same_bytes(path, detail::read_file_bytes(path));
}

// Random samples of `bytes_per_sample` bytes (any bit pattern for integers; finite values
// spread over many binades for floats).
std::vector<std::uint8_t> random_tiff_samples(std::size_t n, int bps, int format, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> out(n * static_cast<std::size_t>(bps / 8));
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t* p = out.data() + i * static_cast<std::size_t>(bps / 8);
    if (format == SAMPLEFORMAT_IEEEFP && bps == 32) {
      const auto v = static_cast<float>(u(rng));
      std::memcpy(p, &v, 4);
    } else if (format == SAMPLEFORMAT_IEEEFP) {
      const double v = u(rng);
      std::memcpy(p, &v, 8);
    } else {
      for (int k = 0; k < bps / 8; ++k) p[k] = static_cast<std::uint8_t>(rng());
    }
  }
  return out;
}

TEST(TiffDirect, PlainFilesOfEveryLayoutAreReadDirectlyAndAgreeWithLibtiff) {
  const fs::path dir = scratch_dir();
  struct Type {
    int bps, format;
  };
  const Type types[] = {{8, SAMPLEFORMAT_UINT},    {16, SAMPLEFORMAT_UINT},
                        {32, SAMPLEFORMAT_UINT},   {8, SAMPLEFORMAT_INT},
                        {16, SAMPLEFORMAT_INT},    {32, SAMPLEFORMAT_INT},
                        {32, SAMPLEFORMAT_IEEEFP}, {64, SAMPLEFORMAT_IEEEFP}};
  int files = 0, read = 0;
  unsigned seed = 1;
  for (const Type& type : types) {
    for (int spp : {1, 2, 3, 4}) {
      for (int photometric : {PHOTOMETRIC_MINISBLACK, PHOTOMETRIC_MINISWHITE, PHOTOMETRIC_RGB}) {
        if (photometric == PHOTOMETRIC_RGB && spp < 3) continue;
        if (photometric == PHOTOMETRIC_MINISWHITE && type.format != SAMPLEFORMAT_UINT) continue;
        for (int rows_per_strip : {1, 5, 0, 1000}) {
          for (bool big : {false, true}) {
            TiffSpec s;
            s.width = 13, s.height = 11, s.spp = spp, s.bps = type.bps;
            s.sample_format = type.format, s.photometric = photometric;
            s.rows_per_strip = rows_per_strip, s.big_endian = big;
            const fs::path path = dir / fmt::format("f{}.tif", files++);
            ASSERT_TRUE(write_tiff(
                path, s, random_tiff_samples(13 * 11 * spp, type.bps, type.format, seed++)));
            SCOPED_TRACE(testing::Message() << "bps " << type.bps << " format " << type.format
                                            << " spp " << spp << " photometric " << photometric
                                            << " rows/strip " << rows_per_strip << " big " << big);
            read += expect_same_tiff(path) == TiffRead::kRead;
          }
        }
      }
    }
  }
  EXPECT_EQ(read, files) << "every plain uncompressed file is read without libtiff";
  EXPECT_GT(files, 300);
}

TEST(TiffDirect, DeclinesWhatItDoesNotReadAndLibtiffReadsIt) {
  const fs::path dir = scratch_dir();
  const auto samples = random_tiff_samples(32 * 32 * 3, 16, SAMPLEFORMAT_UINT, 9);
  TiffSpec base;
  base.width = 32, base.height = 32, base.bps = 16;
  std::vector<std::pair<std::string, TiffSpec>> cases;
  TiffSpec s = base;
  s.compression = COMPRESSION_LZW;
  cases.emplace_back("lzw", s);
  s = base;
  s.compression = COMPRESSION_ADOBE_DEFLATE;
  cases.emplace_back("deflate", s);
  s = base;
  s.tile = 16;
  cases.emplace_back("tiled", s);
  s = base;
  s.orientation = ORIENTATION_BOTRIGHT;
  cases.emplace_back("rotated", s);
  s = base;
  s.spp = 3, s.photometric = PHOTOMETRIC_RGB, s.planar = PLANARCONFIG_SEPARATE;
  cases.emplace_back("planes", s);
  for (const auto& [name, spec] : cases) {
    SCOPED_TRACE(name);
    const fs::path path = dir / (name + ".tif");
    ASSERT_TRUE(write_tiff(path, spec, samples));
    EXPECT_EQ(expect_same_tiff(path), TiffRead::kDeclined);
    EXPECT_NO_THROW(read_image(path));
  }
}

// Every byte of the header and the directory of a small file, replaced by a few values: the
// two readers never disagree (a mutation the direct reader takes must read as libtiff reads
// it; one libtiff refuses must be declined or give the same Error).
TEST(TiffDirect, MutatedHeadersNeverMakeTheReadersDisagree) {
  const fs::path dir = scratch_dir();
  for (bool big : {false, true}) {
    TiffSpec s;
    s.width = 6, s.height = 5, s.spp = 3, s.bps = 16, s.photometric = PHOTOMETRIC_RGB;
    s.rows_per_strip = 2, s.big_endian = big;
    const fs::path path = dir / (big ? "mm.tif" : "ii.tif");
    ASSERT_TRUE(write_tiff(path, s, random_tiff_samples(6 * 5 * 3, 16, SAMPLEFORMAT_UINT, 3)));
    const std::vector<std::uint8_t> original = detail::read_file_bytes(path);
    ASSERT_EQ(expect_same_bytes(path, original), TiffRead::kRead);
    int read = 0, declined = 0, errors = 0;
    const fs::path mutated = dir / "mutated.tif";
    for (std::size_t i = 0; i < original.size(); ++i) {
      for (std::uint8_t v : {std::uint8_t{0}, std::uint8_t{1}, std::uint8_t{0xff},
                             static_cast<std::uint8_t>(original[i] + 1)}) {
        if (v == original[i]) continue;
        std::vector<std::uint8_t> b = original;
        b[i] = v;
        testing_util::write_bytes(mutated, b);
        SCOPED_TRACE(testing::Message() << "byte " << i << " = " << int{v} << " big " << big);
        const TiffRead d = expect_same_bytes(mutated, b);
        read += d == TiffRead::kRead, declined += d == TiffRead::kDeclined;
        errors += d == TiffRead::kSameError;
        if (testing::Test::HasFailure()) return;
      }
    }
    // Pixel bytes and unused tags are mutations it reads; the structure's are not.
    EXPECT_GT(read, 100);
    EXPECT_GT(declined, 100);
  }
}

TEST(TiffDirect, NonFinitePixelsAreTheSameErrorAsLibtiffs) {
  const fs::path dir = scratch_dir();
  std::vector<float> v(4 * 3, 1.0f);
  v[5] = std::numeric_limits<float>::quiet_NaN();
  TiffSpec s;
  s.width = 4, s.height = 3, s.bps = 32, s.sample_format = SAMPLEFORMAT_IEEEFP;
  const fs::path path = dir / "nan.tif";
  ASSERT_TRUE(write_tiff(path, s, testing_util::as_bytes(v)));
  EXPECT_EQ(expect_same_tiff(path), TiffRead::kSameError);
  EXPECT_THROW(read_image(path), Error);
}

TEST(TiffDirect, TruncatedFileIsDeclinedAndLibtiffsError) {
  const fs::path dir = scratch_dir();
  TiffSpec s;
  s.width = 64, s.height = 64, s.bps = 16, s.rows_per_strip = 64;
  const fs::path path = dir / "whole.tif";
  ASSERT_TRUE(write_tiff(path, s, random_tiff_samples(64 * 64, 16, SAMPLEFORMAT_UINT, 4)));
  std::vector<std::uint8_t> b = detail::read_file_bytes(path);
  // libtiff writes the directory after the pixels: cut into the strip, keep the directory.
  const std::uint32_t ifd = b[4] | b[5] << 8 | b[6] << 16 | static_cast<std::uint32_t>(b[7]) << 24;
  ASSERT_GT(ifd, 8000u);
  std::vector<std::uint8_t> cut(b.begin(), b.begin() + 4000);
  cut.insert(cut.end(), b.begin() + ifd, b.end());
  const std::uint32_t at = 4000;
  cut[4] = at & 0xff, cut[5] = at >> 8 & 0xff, cut[6] = at >> 16 & 0xff, cut[7] = at >> 24;
  const fs::path short_path = dir / "short.tif";
  testing_util::write_bytes(short_path, cut);
  EXPECT_NE(expect_same_tiff(short_path), TiffRead::kRead);
  EXPECT_THROW(read_image(short_path), Error);
}

TEST(TiffDirect, RealFramesAreReadDirectly) {
  const fs::path real = fs::path(STARTRAIL_SHARED_DIR) / "data" / "real";
  if (!fs::exists(real)) GTEST_SKIP() << real << " not found: real frames skipped";
  int n = 0;
  for (const auto& e : fs::directory_iterator(real)) {
    if (e.path().extension() != ".tiff") continue;
    SCOPED_TRACE(e.path().string());
    EXPECT_EQ(expect_same_tiff(e.path()), TiffRead::kRead);
    ++n;
  }
  EXPECT_EQ(n, 2);
}

}  // namespace
}  // namespace startrail
