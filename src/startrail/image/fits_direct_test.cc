// Differential proof of the direct FITS reader: every file is read both ways (direct and
// cfitsio, forced) and must give the same pixels bit for bit and the same FrameInfo field
// by field, or the same Error; the direct reader may decline (then read_fits uses cfitsio).
#include "startrail/image/fits_direct.h"

#include <fitsio.h>
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/test_util.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;
using testing_util::scratch_dir;

template <typename T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// How the direct reader handled a file (after checking it agrees with cfitsio).
enum class Direct { kRead, kSameError, kDeclined };

Direct expect_same(const fs::path& path) {
  SCOPED_TRACE(path.string());
  Image direct;
  bool took = false;
  std::string direct_error;
  try {
    took = detail::read_fits_direct(path, direct);
  } catch (const Error& e) {
    direct_error = e.what();
  }
  Image ref;
  std::string ref_error;
  try {
    ref = detail::read_fits_cfitsio(path);
  } catch (const Error& e) {
    ref_error = e.what();
  }
  if (!direct_error.empty()) {
    EXPECT_EQ(direct_error, ref_error);
    return Direct::kSameError;
  }
  if (!took) {
    EXPECT_TRUE(direct.data.empty());  // untouched
    return Direct::kDeclined;
  }
  EXPECT_EQ(ref_error, "") << "the direct reader read a file cfitsio refuses";
  if (!ref_error.empty()) return Direct::kRead;
  EXPECT_EQ(direct.width, ref.width);
  EXPECT_EQ(direct.height, ref.height);
  EXPECT_EQ(direct.data.size(), ref.data.size());
  if (direct.data.size() == ref.data.size()) {
    EXPECT_EQ(std::memcmp(direct.data.data(), ref.data.data(), 4 * ref.data.size()), 0)
        << "pixels differ";
  }
  const FrameInfo& a = direct.info;
  const FrameInfo& b = ref.info;
  EXPECT_EQ(a.time_s.has_value(), b.time_s.has_value());
  if (a.time_s && b.time_s) {
    EXPECT_TRUE(same_bits(*a.time_s, *b.time_s));
  }
  EXPECT_EQ(a.date_obs, b.date_obs);
  EXPECT_EQ(a.exposure_s.has_value(), b.exposure_s.has_value());
  if (a.exposure_s && b.exposure_s) {
    EXPECT_TRUE(same_bits(*a.exposure_s, *b.exposure_s));
  }
  EXPECT_EQ(a.attitude.has_value(), b.attitude.has_value());
  if (a.attitude && b.attitude) {
    EXPECT_EQ(a.attitude->coeffs(), b.attitude->coeffs());
  }
  EXPECT_EQ(a.bit_depth, b.bit_depth);
  EXPECT_TRUE(same_bits(a.saturation, b.saturation)) << a.saturation << " vs " << b.saturation;
  EXPECT_EQ(a.keywords, b.keywords);
  return Direct::kRead;
}

// A 2-D (or 3-D with NAXIS3 = 1) image written with cfitsio: raw values given in FITS
// order, then `extra` adds cards.
template <typename T, typename Extra>
void write_cfitsio(const fs::path& path, int bitpix, int datatype, long w, long h,
                   const std::vector<T>& raw, Extra extra, int naxis = 2) {
  fitsfile* f = nullptr;
  int status = 0;
  fits_create_file(&f, ("!" + path.string()).c_str(), &status);
  long naxes[3] = {w, h, 1};
  fits_create_img(f, bitpix, naxis, naxes, &status);
  extra(f, status);
  fits_set_bscale(f, 1.0, 0.0, &status);  // write the raw values as given
  fits_write_img(f, datatype, 1, static_cast<LONGLONG>(raw.size()), const_cast<T*>(raw.data()),
                 &status);
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0) << "cfitsio status " << status;
}
const auto kNoCards = [](fitsfile*, int&) {};

template <typename T>
std::vector<T> random_raw(std::size_t n, double lo, double hi, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<T> v(n);
  for (auto& x : v) x = static_cast<T>(u(rng));
  return v;
}

TEST(FitsDirect, WriteFitsU16FilesAgree) {
  const fs::path dir = scratch_dir();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-100.0f, 70000.0f);
  const int sizes[][2] = {{1, 1}, {37, 23}, {64, 64}, {1024, 3}, {5, 700}};
  int k = 0;
  for (const auto& s : sizes) {
    Image img(s[0], s[1]);
    for (float& v : img.data) v = u(rng);
    img.info.time_s = 12.5 + k;
    img.info.date_obs = "2026-12-15T14:00:00.125";
    img.info.exposure_s = 0.05;
    img.info.attitude = Eigen::Quaterniond(0.5, -0.5, 0.5, 0.5);
    img.info.saturation = 4095;
    img.info.bit_depth = 12;
    img.info.keywords["OBJECT"] = "Orion's belt";
    img.info.keywords["LONGNOTE"] =
        std::string(150, 'x') + " it''s & more ' quotes and trailing blanks   ";
    img.info.keywords["AMPERS"] = "ends with &";
    img.info.keywords["GAIN"] = "1.25";
    img.info.keywords["NCOADD"] = "3";
    img.info.keywords["COOLED"] = "T";
    img.info.keywords["EMPTY"] = "";
    const fs::path p = dir / ("u16_" + std::to_string(k++) + ".fits");
    write_fits_u16(p, img);
    EXPECT_EQ(expect_same(p), Direct::kRead);
    // And read_fits (what read_image uses) gives that.
    const Image back = read_image(p);
    EXPECT_EQ(back.info.keywords.at("LONGNOTE"),
              img.info.keywords["LONGNOTE"].substr(0, img.info.keywords["LONGNOTE"].size() - 3));
    EXPECT_EQ(back.info.keywords.at("OBJECT"), "Orion's belt");
  }
}

TEST(FitsDirect, EveryBitpixScaleAndBlankAgrees) {
  const fs::path dir = scratch_dir();
  const long w = 19, h = 11;
  const std::size_t n = static_cast<std::size_t>(w * h);
  int k = 0;
  auto path = [&] { return dir / ("f" + std::to_string(k++) + ".fits"); };
  const double scales[][2] = {{1, 0}, {1, 32768}, {2.5, -3.25}, {-0.01, 1e4}, {1, -128}};
  for (const auto& sz : scales) {
    auto cards = [&](fitsfile* f, int& st) {
      if (sz[0] != 1 || sz[1] != 0) {
        fits_write_key_dbl(f, "BSCALE", sz[0], -15, "scale", &st);
        fits_write_key_dbl(f, "BZERO", sz[1], -15, nullptr, &st);
      }
    };
    auto p8 = path();
    write_cfitsio(p8, BYTE_IMG, TBYTE, w, h, random_raw<unsigned char>(n, 0, 255.9, 1), cards);
    EXPECT_EQ(expect_same(p8), Direct::kRead);
    auto p16 = path();
    write_cfitsio(p16, SHORT_IMG, TSHORT, w, h, random_raw<short>(n, -32768, 32767.9, 2), cards);
    EXPECT_EQ(expect_same(p16), Direct::kRead);
    auto p32 = path();
    write_cfitsio(p32, LONG_IMG, TINT, w, h, random_raw<int>(n, -2147483648.0, 2147483647.0, 3),
                  cards);
    EXPECT_EQ(expect_same(p32), Direct::kRead);
  }
  // Floating point, with the values cfitsio treats specially: -0, subnormals, extremes.
  std::vector<float> f32 = random_raw<float>(n, -1e30, 1e30, 4);
  f32[0] = -0.0f;
  f32[1] = std::numeric_limits<float>::denorm_min();
  f32[2] = -FLT_MAX;
  f32[3] = FLT_MIN;
  const auto pf = path();
  write_cfitsio(pf, FLOAT_IMG, TFLOAT, w, h, f32, kNoCards);
  EXPECT_EQ(expect_same(pf), Direct::kRead);
  std::vector<double> f64 = random_raw<double>(n, -1e30, 1e30, 5);
  f64[0] = -0.0;
  f64[1] = 1e-310;
  f64[2] = 1e-42;  // a float subnormal from a normal double
  f64[3] = static_cast<double>(FLT_MAX);
  const auto pd = path();
  write_cfitsio(pd, DOUBLE_IMG, TDOUBLE, w, h, f64, kNoCards);
  EXPECT_EQ(expect_same(pd), Direct::kRead);
  f64[5] = 1e39;  // beyond float: cfitsio reports an overflow; the direct reader declines
  const auto po = path();
  write_cfitsio(po, DOUBLE_IMG, TDOUBLE, w, h, f64, kNoCards);
  EXPECT_EQ(expect_same(po), Direct::kDeclined);
  // NaN and infinity: the same "not finite" Error both ways.
  f32[7] = std::numeric_limits<float>::infinity();
  f32[9] = std::numeric_limits<float>::quiet_NaN();
  const auto pn = path();
  write_cfitsio(pn, FLOAT_IMG, TFLOAT, w, h, f32, kNoCards);
  EXPECT_EQ(expect_same(pn), Direct::kSameError);
  // BLANK: unused, then used by a pixel (the same Error both ways).
  auto blank = [](long long b) {
    return [b](fitsfile* f, int& st) {
      fits_write_key_lng(f, "BZERO", 32768, nullptr, &st);
      fits_write_key_lng(f, "BLANK", b, "undefined", &st);
    };
  };
  std::vector<short> s16 = random_raw<short>(n, -30000, 30000, 6);
  const auto pb = path();
  write_cfitsio(pb, SHORT_IMG, TSHORT, w, h, s16, blank(-32768));
  EXPECT_EQ(expect_same(pb), Direct::kRead);
  s16[17] = -32768;
  const auto pb2 = path();
  write_cfitsio(pb2, SHORT_IMG, TSHORT, w, h, s16, blank(-32768));
  EXPECT_EQ(expect_same(pb2), Direct::kSameError);
  // NAXIS 3 with NAXIS3 = 1.
  const auto p3 = path();
  write_cfitsio(p3, SHORT_IMG, TSHORT, w, h, s16, kNoCards, 3);
  EXPECT_EQ(expect_same(p3), Direct::kRead);
}

TEST(FitsDirect, HeaderCardsAgree) {
  const fs::path dir = scratch_dir();
  const std::vector<short> raw(6 * 4, 100);
  int k = 0;
  auto check = [&](auto cards, Direct want) {
    const fs::path p = dir / ("h" + std::to_string(k++) + ".fits");
    write_cfitsio(p, SHORT_IMG, TSHORT, 6, 4, raw, cards);
    EXPECT_EQ(expect_same(p), want) << p;
  };
  check(
      [](fitsfile* f, int& st) {
        fits_write_key_longstr(f, "LONG1", (std::string(200, 'a') + "'b''c  ").c_str(), "c", &st);
        fits_write_key_longstr(f, "LONG2", "short", nullptr, &st);
        fits_write_key_str(f, "QUOTE", "it's", "a quote", &st);
        fits_write_key_str(f, "BLANKS", "   ", nullptr, &st);
        fits_write_key_str(f, "LEAD", "  lead", nullptr, &st);
        fits_write_key_log(f, "FLAG", 1, "logical", &st);
        fits_write_key_log(f, "NOFLAG", 0, nullptr, &st);
        fits_write_key_lng(f, "COUNT", -42, nullptr, &st);
        fits_write_key_dbl(f, "REAL", 1.5e-300, -17, "tiny", &st);
        fits_write_key_fixdbl(f, "FIXED", 2.25, 3, nullptr, &st);
        fits_write_comment(f, "a comment card, with = and 'quotes'", &st);
        fits_write_history(f, "history", &st);
        fits_write_key_dbl(f, "TIME_S", 3.25, -17, nullptr, &st);
        fits_write_key_dbl(f, "EXPTIME", 0.1, -17, nullptr, &st);
        fits_write_key_str(f, "DATE-OBS", "2026-01-02T03:04:05", nullptr, &st);
        fits_write_key_dbl(f, "SATURATE", 1e4, -17, nullptr, &st);
        fits_write_key_lng(f, "BITDEPTH", 14, nullptr, &st);
        fits_write_key_dbl(f, "Q0", 1.0, -17, nullptr, &st);
        fits_write_key_dbl(f, "Q1", 0.0, -17, nullptr, &st);
        fits_write_key_dbl(f, "Q2", 0.0, -17, nullptr, &st);
        fits_write_key_dbl(f, "Q3", 0.0, -17, nullptr, &st);
        fits_write_record(f, "FREE    =     7.5E3 / free format value", &st);
        fits_write_record(f, "DEXP    = 1.0D2", &st);
        fits_write_record(f, "", &st);  // a blank card
      },
      Direct::kRead);
  // Bad values startrail reads: the same Error both ways.
  check([](fitsfile* f, int& st) { fits_write_key_str(f, "TIME_S", "soon", nullptr, &st); },
        Direct::kSameError);
  check([](fitsfile* f, int& st) { fits_write_key_lng(f, "BITDEPTH", 99, nullptr, &st); },
        Direct::kSameError);
  check([](fitsfile* f, int& st) { fits_write_key_dbl(f, "Q0", 1.0, -17, nullptr, &st); },
        Direct::kSameError);
  // Cards the direct reader leaves to cfitsio: duplicates, HIERARCH, complex values,
  // lower-case names, undefined values.
  check(
      [](fitsfile* f, int& st) {
        fits_write_key_lng(f, "DUP", 1, nullptr, &st);
        fits_write_key_lng(f, "DUP", 2, nullptr, &st);
      },
      Direct::kDeclined);
  check([](fitsfile* f, int& st) { fits_write_record(f, "HIERARCH ESO A = 1", &st); },
        Direct::kDeclined);
  check([](fitsfile* f, int& st) { fits_write_record(f, "CPLX    = (1.0, 2.0)", &st); },
        Direct::kDeclined);
  check([](fitsfile* f, int& st) { fits_write_record(f, "UNDEF   =   / nothing", &st); },
        Direct::kDeclined);
}

TEST(FitsDirect, OtherStructuresDecline) {
  const fs::path dir = scratch_dir();
  const std::vector<short> raw(8 * 5, 7);
  // The image in an extension (empty primary HDU).
  {
    const fs::path p = dir / "ext.fits";
    fitsfile* f = nullptr;
    int st = 0;
    fits_create_file(&f, ("!" + p.string()).c_str(), &st);
    fits_create_img(f, BYTE_IMG, 0, nullptr, &st);
    long naxes[2] = {8, 5};
    fits_create_img(f, SHORT_IMG, 2, naxes, &st);
    fits_write_img(f, TSHORT, 1, 40, const_cast<short*>(raw.data()), &st);
    fits_close_file(f, &st);
    ASSERT_EQ(st, 0);
    EXPECT_EQ(expect_same(p), Direct::kDeclined);
  }
  // A compressed image.
  {
    const fs::path p = dir / "rice.fits";
    fitsfile* f = nullptr;
    int st = 0;
    fits_create_file(&f, ("!" + p.string() + "[compress R]").c_str(), &st);
    long naxes[2] = {8, 5};
    fits_create_img(f, SHORT_IMG, 2, naxes, &st);
    fits_write_img(f, TSHORT, 1, 40, const_cast<short*>(raw.data()), &st);
    fits_close_file(f, &st);
    ASSERT_EQ(st, 0);
    EXPECT_EQ(expect_same(p), Direct::kDeclined);
  }
  // Truncated (every length from the header on) and extended files.
  const fs::path good = dir / "good.fits";
  write_cfitsio(good, SHORT_IMG, TSHORT, 8, 5, raw, kNoCards);
  EXPECT_EQ(expect_same(good), Direct::kRead);
  std::ifstream in(good, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  for (std::size_t len :
       {std::size_t{0}, std::size_t{100}, std::size_t{2880}, std::size_t{2960}, bytes.size() - 1}) {
    const fs::path p = dir / ("cut" + std::to_string(len) + ".fits");
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(len));
    EXPECT_EQ(expect_same(p), Direct::kDeclined);
  }
  const fs::path longer = dir / "longer.fits";
  std::ofstream(longer, std::ios::binary) << bytes << std::string(2880, '\0');
  EXPECT_EQ(expect_same(longer), Direct::kDeclined);
  // A lower-case name (cfitsio's writer upper-cases names: patched in afterwards).
  const fs::path lower = dir / "lower.fits";
  write_cfitsio(lower, SHORT_IMG, TSHORT, 8, 5, raw,
                [](fitsfile* f, int& st) { fits_write_key_lng(f, "LOWER", 1, nullptr, &st); });
  std::fstream io(lower, std::ios::binary | std::ios::in | std::ios::out);
  std::string head(2880, ' ');
  io.read(head.data(), 2880);
  const std::size_t at = head.find("LOWER   =");
  ASSERT_NE(at, std::string::npos);
  io.seekp(static_cast<std::streamoff>(at));
  io.write("lower", 5);
  io.close();
  EXPECT_EQ(expect_same(lower), Direct::kDeclined);
}

// Random byte changes in the header of a file the direct reader takes: whatever it does
// with each must agree with cfitsio (seeded: the same files every run).
TEST(FitsDirect, MutatedHeadersAgree) {
  const fs::path dir = scratch_dir();
  const std::vector<short> raw(6 * 4, 1234);
  const fs::path good = dir / "good.fits";
  write_cfitsio(good, SHORT_IMG, TSHORT, 6, 4, raw, [](fitsfile* f, int& st) {
    fits_write_key_dbl(f, "BZERO", 32768, -17, nullptr, &st);
    fits_write_key_lng(f, "BLANK", 5, nullptr, &st);
    fits_write_key_longstr(f, "NOTE", (std::string(100, 'n') + "'").c_str(), "c", &st);
    fits_write_key_dbl(f, "TIME_S", 1.5, -17, nullptr, &st);
    fits_write_key_log(f, "FLAG", 1, nullptr, &st);
  });
  std::ifstream in(good, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const std::size_t end_card = bytes.find("END     ");
  ASSERT_NE(end_card, std::string::npos);
  const std::string alphabet = " =/'&-+.0123456789EDTFABLNKSXZ()a\x01\x7f";
  std::mt19937 rng(11);
  int counts[3] = {0, 0, 0};
  const fs::path p = dir / "m.fits";
  for (int trial = 0; trial < 1500; ++trial) {
    std::string m = bytes;
    const int changes = 1 + trial % 3;
    for (int c = 0; c < changes; ++c) {
      const std::size_t at = rng() % (end_card + 80);
      m[at] = alphabet[rng() % alphabet.size()];
    }
    // Removed, not truncated: ext4 flushes a truncated file on close (~4 ms each).
    fs::remove(p);
    std::ofstream(p, std::ios::binary).write(m.data(), static_cast<long>(m.size()));
    counts[static_cast<int>(expect_same(p))]++;
    if (HasFailure()) {
      ADD_FAILURE() << "trial " << trial;
      break;
    }
  }
  // Most mutations keep a readable file (a changed comment or value): the direct reader
  // must take a good share of them, or this test proves nothing.
  std::cout << counts[0] << " read, " << counts[1] << " same error, " << counts[2] << " declined\n";
  EXPECT_GT(counts[0], 300) << counts[0] << " read, " << counts[1] << " same error, " << counts[2]
                            << " declined";
}

// A frame of `startrail simulate` (64 x 48, committed as a fuzz seed): TIME_S, DATE-OBS,
// EXPTIME, Q0..Q3, SATURATE, BITDEPTH and the scenario's cards.
TEST(FitsDirect, SimulatorFrameAgrees) {
  const fs::path p =
      fs::path(STARTRAIL_SOURCE_DIR) / "fuzz" / "corpus" / "fits" / "simulate_64x48.fits";
  ASSERT_EQ(expect_same(p), Direct::kRead);
  Image img;
  ASSERT_TRUE(detail::read_fits_direct(p, img));
  EXPECT_EQ(img.width, 64);
  EXPECT_EQ(img.height, 48);
  EXPECT_EQ(img.info.time_s, 1.0);
  EXPECT_EQ(img.info.date_obs, "2016-06-22T10:00:01.000Z");
  EXPECT_EQ(img.info.saturation, 60000.0);
  ASSERT_TRUE(img.info.attitude.has_value());
  EXPECT_EQ(img.info.attitude->w(), 0.5842366754003715);
  EXPECT_EQ(img.info.keywords.at("SCENARIO"), "paper");
  EXPECT_EQ(img.info.keywords.at("BIAS"), "10000");
}

TEST(FitsDirect, FuzzCorpusAgrees) {
  const fs::path corpus = fs::path(STARTRAIL_SOURCE_DIR) / "fuzz" / "corpus" / "fits";
  int files = 0;
  for (const auto& entry : fs::directory_iterator(corpus)) {
    expect_same(entry.path());
    ++files;
  }
  EXPECT_GE(files, 1);
}

}  // namespace
}  // namespace startrail
