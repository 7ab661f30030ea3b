// Bad input: every reader must throw startrail::Error (naming the file) or return a valid
// image — never crash, hang, print or throw anything else — on missing, empty, truncated,
// corrupted, unsupported or absurdly large files. Run under ASan+UBSan in CI.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>

#include "startrail/core/error.h"
#include "startrail/core/random.h"
#include "startrail/image/image_io.h"
#include "startrail/image/test_util.h"
#include "startrail/image/test_writers.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;
using testing_util::as_bytes;
using testing_util::scratch_dir;
using testing_util::write_bytes;
using Bytes = std::vector<std::uint8_t>;

Bytes file_bytes(const fs::path& p) {
  Bytes b(fs::file_size(p));
  std::ifstream(p, std::ios::binary)
      .read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(b.size()));
  return b;
}

// Error naming the file, or a consistent image of finite values.
void expect_error_or_valid(const fs::path& p, const std::string& what) {
  try {
    Image img = read_image(p);
    ASSERT_GE(img.width, 1) << what;
    ASSERT_GE(img.height, 1) << what;
    ASSERT_EQ(img.data.size(), static_cast<std::size_t>(img.width) * img.height) << what;
    for (float v : img.data) ASSERT_TRUE(std::isfinite(v)) << what;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(p.filename().string()), std::string::npos)
        << what << ": " << e.what();
  }
}

void expect_error(const fs::path& p, const std::string& needle = "") {
  try {
    read_image(p);
    ADD_FAILURE() << p << ": expected Error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(p.filename().string()), std::string::npos) << m;
    if (!needle.empty()) {
      EXPECT_NE(m.find(needle), std::string::npos) << m;
    }
  }
}

// Small valid files of every format, with some structure (gradient + marker).
std::vector<std::pair<std::string, Bytes>> sample_files(const fs::path& dir) {
  const int w = 16, h = 12;
  Image img(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) img.at(x, y) = static_cast<float>(x * 13 + y * 7);
  }
  img.info.time_s = 1.5;
  img.info.attitude = Eigen::Quaterniond(1, 0, 0, 0);
  std::vector<std::pair<std::string, Bytes>> out;
  write_fits_u16(dir / "s.fits", img);
  out.emplace_back("fits", file_bytes(dir / "s.fits"));
  write_png(dir / "s.png", img, 16);
  out.emplace_back("png", file_bytes(dir / "s.png"));
  std::vector<std::uint16_t> g16(img.data.begin(), img.data.end());
  testing_util::TiffSpec t{w, h};
  t.bps = 16;
  t.rows_per_strip = 5;
  testing_util::write_tiff(dir / "s.tif", t, as_bytes(g16));
  out.emplace_back("tiff", file_bytes(dir / "s.tif"));
  t.bps = 8;
  t.tile = 16;
  t.compression = COMPRESSION_LZW;
  std::vector<std::uint8_t> g8(img.data.begin(), img.data.end());
  testing_util::write_tiff(dir / "st.tif", t, g8);
  out.emplace_back("tiff-tiled-lzw", file_bytes(dir / "st.tif"));
  testing_util::write_jpeg(dir / "s.jpg", w, h, 1, g8);
  out.emplace_back("jpeg", file_bytes(dir / "s.jpg"));
  std::string pgm = "P5\n16 12\n255\n";
  pgm.append(g8.begin(), g8.end());
  out.emplace_back("pgm", Bytes(pgm.begin(), pgm.end()));
  std::string p2 = "P2 4 2 300\n";
  for (int i = 0; i < 8; ++i) p2 += std::to_string(i * 37) + " ";
  out.emplace_back("pgm-ascii", Bytes(p2.begin(), p2.end()));
  return out;
}

TEST(BadInput, MissingEmptyFolderRandomAndUnsupported) {
  const fs::path dir = scratch_dir();
  expect_error(dir / "nope.fits", "cannot open");
  EXPECT_THROW(detect_image_format(dir / "nope.fits"), Error);
  write_bytes(dir / "empty.png", std::string());
  EXPECT_EQ(detect_image_format(dir / "empty.png"), ImageFormat::kUnknown);
  expect_error(dir / "empty.png", "empty");
  expect_error(dir, "folder");
  auto rng = make_rng(7, 0);
  Bytes noise(5000);
  for (auto& b : noise) b = static_cast<std::uint8_t>(rng());
  noise[0] = 'x';
  write_bytes(dir / "noise.bin", noise);
  expect_error(dir / "noise.bin", "unrecognised");
  write_bytes(dir / "a.gif", std::string("GIF89a\x01\x00\x01\x00", 10));
  expect_error(dir / "a.gif", "unrecognised");
  write_bytes(dir / "a.bmp", std::string("BM\x3a\x00\x00\x00", 6));
  expect_error(dir / "a.bmp", "unrecognised");
}

TEST(BadInput, AbsurdDimensionsRefusedBeforeAllocating) {
  const fs::path dir = scratch_dir();
  // FITS header only, claiming 20000 x 20000 (4e8 pixels > 2^28).
  auto card = [](const std::string& s) { return s + std::string(80 - s.size(), ' '); };
  std::string hdr =
      card("SIMPLE  =                    T") + card("BITPIX  =                   16") +
      card("NAXIS   =                    2") + card("NAXIS1  =                20000") +
      card("NAXIS2  =                20000") + card("END");
  hdr.resize(2880, ' ');
  write_bytes(dir / "big.fits", hdr);
  expect_error(dir / "big.fits", "too large");
  // ... and 70000 x 1 (side too long), and 100 x 100 without data (truncated).
  std::string wide = hdr;
  wide.replace(3 * 80, 80, card("NAXIS1  =                70000"));
  wide.replace(4 * 80, 80, card("NAXIS2  =                    1"));
  write_bytes(dir / "wide.fits", wide);
  expect_error(dir / "wide.fits", "too large");
  std::string nodata = hdr;
  nodata.replace(3 * 80, 80, card("NAXIS1  =                  100"));
  nodata.replace(4 * 80, 80, card("NAXIS2  =                  100"));
  write_bytes(dir / "nodata.fits", nodata);
  expect_error(dir / "nodata.fits", "truncated");

  const auto files = sample_files(dir);
  // PNG: patch IHDR to 20000 x 20000 with a correct CRC.
  Bytes png = files[1].second;
  auto put32 = [](Bytes& b, std::size_t at, std::uint32_t v) {
    b[at] = static_cast<std::uint8_t>(v >> 24);
    b[at + 1] = static_cast<std::uint8_t>(v >> 16);
    b[at + 2] = static_cast<std::uint8_t>(v >> 8);
    b[at + 3] = static_cast<std::uint8_t>(v);
  };
  put32(png, 16, 20000);
  put32(png, 20, 20000);
  put32(png, 29, static_cast<std::uint32_t>(crc32(0, png.data() + 12, 17)));
  write_bytes(dir / "big.png", png);
  expect_error(dir / "big.png", "too large");
  put32(png, 16, 0);
  put32(png, 29, static_cast<std::uint32_t>(crc32(0, png.data() + 12, 17)));
  write_bytes(dir / "zero.png", png);
  expect_error(dir / "zero.png");

  // JPEG: patch the SOF0 frame size to 60000 x 60000.
  Bytes jpg = files[4].second;
  std::size_t sof = 0;
  for (std::size_t i = 2; i + 8 < jpg.size(); ++i) {
    if (jpg[i] == 0xFF && jpg[i + 1] == 0xC0) {
      sof = i;
      break;
    }
  }
  ASSERT_GT(sof, 0u);
  jpg[sof + 5] = 0xEA;  // height 0xEA60 = 60000
  jpg[sof + 6] = 0x60;
  jpg[sof + 7] = 0xEA;  // width
  jpg[sof + 8] = 0x60;
  write_bytes(dir / "big.jpg", jpg);
  expect_error(dir / "big.jpg", "too large");

  // TIFF: 70000 x 1 written by libtiff itself.
  testing_util::TiffSpec t{70000, 1};
  ASSERT_TRUE(testing_util::write_tiff(dir / "wide.tif", t, Bytes(70000, 3)));
  expect_error(dir / "wide.tif", "too large");
}

TEST(BadInput, TruncatedFilesOfEveryFormat) {
  const fs::path dir = scratch_dir();
  for (const auto& [name, bytes] : sample_files(dir)) {
    // Every length in the first 300 bytes (headers), then ~60 lengths over the rest.
    const std::size_t step = std::max<std::size_t>(1, bytes.size() / 60);
    for (std::size_t len = 0; len < bytes.size(); len += (len < 300 ? 1 : step)) {
      const fs::path p = dir / ("cut_" + name + ".img");
      write_bytes(p, Bytes(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(len)));
      expect_error_or_valid(p, name + " cut at " + std::to_string(len));
    }
  }
  // Formats that carry their size must notice a cut in the pixel data.
  for (const auto& [name, bytes] : sample_files(dir)) {
    if (name == "pgm-ascii") continue;  // ends with whitespace: cutting it is still valid
    const fs::path p = dir / ("half_" + name + ".img");
    write_bytes(p,
                Bytes(bytes.begin(), bytes.end() - static_cast<std::ptrdiff_t>(bytes.size() / 4)));
    expect_error(p);
  }
}

// Mutations per sample file; STARTRAIL_FUZZ_ITERATIONS overrides (e.g. 20000 for a long
// local run under ASan) and STARTRAIL_FUZZ_SEED changes the seed.
int fuzz_iterations() {
  const char* env = std::getenv("STARTRAIL_FUZZ_ITERATIONS");
  return env ? std::max(1, std::atoi(env)) : 150;
}
std::uint64_t fuzz_seed() {
  const char* env = std::getenv("STARTRAIL_FUZZ_SEED");
  return env ? std::strtoull(env, nullptr, 10) : 20261213;
}

TEST(BadInput, RandomByteFlipsNeverCrash) {
  const fs::path dir = scratch_dir();
  const int iterations = fuzz_iterations();
  int errors = 0, images = 0;
  for (const auto& [name, bytes] : sample_files(dir)) {
    auto rng = make_rng(fuzz_seed(), std::hash<std::string>{}(name));
    for (int trial = 0; trial < iterations; ++trial) {
      Bytes b = bytes;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int f = 0; f < flips; ++f) {
        const std::size_t at = rng() % b.size();
        b[at] = static_cast<std::uint8_t>(trial % 3 == 0 ? b[at] ^ (1u << (rng() % 8)) : rng());
      }
      const fs::path p = dir / ("flip_" + name + ".img");
      write_bytes(p, b);
      try {
        Image img = read_image(p);
        ASSERT_EQ(img.data.size(), static_cast<std::size_t>(img.width) * img.height);
        ++images;
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(p.filename().string()), std::string::npos) << e.what();
        ++errors;
      }
    }
  }
  // Both outcomes must occur (flips in pixel data give images, flips in headers errors).
  EXPECT_GT(errors, 0);
  EXPECT_GT(images, 0);
}

}  // namespace
}  // namespace startrail
