#include <fitsio.h>
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <fstream>
#include <limits>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/test_util.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;
using testing_util::scratch_dir;

// A FITS file written directly with cfitsio, rows given top-first in `top_first`
// (our convention); written bottom-first as FITS requires. `scale`/`zero` set BSCALE/BZERO
// (applied by cfitsio when writing the physical values given).
template <typename T>
void write_raw_fits(const fs::path& path, int bitpix, int datatype, int w, int h,
                    const std::vector<T>& top_first, double scale = 1.0, double zero = 0.0,
                    bool extension = false) {
  fitsfile* f = nullptr;
  int status = 0;
  fits_create_file(&f, ("!" + path.string()).c_str(), &status);
  long naxes[2] = {w, h};
  if (extension) {
    fits_create_img(f, BYTE_IMG, 0, nullptr, &status);  // empty primary HDU
  }
  fits_create_img(f, bitpix, 2, naxes, &status);
  if (scale != 1.0 || zero != 0.0) {
    fits_write_key_dbl(f, "BSCALE", scale, -15, nullptr, &status);
    fits_write_key_dbl(f, "BZERO", zero, -15, nullptr, &status);
    fits_set_bscale(f, scale, zero, &status);
  }
  std::vector<T> fits_order(top_first.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      fits_order[static_cast<std::size_t>(h - 1 - y) * w + x] =
          top_first[static_cast<std::size_t>(y) * w + x];
    }
  }
  fits_write_img(f, datatype, 1, static_cast<LONGLONG>(fits_order.size()),
                 const_cast<T*>(fits_order.data()), &status);
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0) << "cfitsio status " << status;
}

Image ramp(int w, int h) {
  Image img(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) img.at(x, y) = static_cast<float>((x * 7 + y * 1013) % 65536);
  }
  return img;
}

TEST(FitsIo, U16RoundTripIsExact) {
  const fs::path dir = scratch_dir();
  Image img = ramp(37, 23);
  img.at(0, 0) = 0.0f;
  img.at(1, 0) = 65535.0f;
  img.at(2, 0) = 32767.0f;
  img.at(3, 0) = 32768.0f;
  write_fits_u16(dir / "a.fits", img);
  EXPECT_EQ(detect_image_format(dir / "a.fits"), ImageFormat::kFits);
  const Image back = read_image(dir / "a.fits");
  ASSERT_EQ(back.width, 37);
  ASSERT_EQ(back.height, 23);
  EXPECT_EQ(back.data, img.data);
  EXPECT_EQ(back.info.bit_depth, 16);
  EXPECT_EQ(back.info.saturation, 65535.0);
}

TEST(FitsIo, WriterRoundsAndClamps) {
  const fs::path dir = scratch_dir();
  Image img(4, 1);
  img.data = {-5.0f, 1.4f, 1.6f, 70000.0f};
  write_fits_u16(dir / "c.fits", img);
  const Image back = read_image(dir / "c.fits");
  EXPECT_EQ(back.data, (std::vector<float>{0.0f, 1.0f, 2.0f, 65535.0f}));
}

TEST(FitsIo, HeaderCardsRoundTrip) {
  const fs::path dir = scratch_dir();
  Image img = ramp(8, 5);
  img.info.time_s = 0.1 + 0.2;  // not representable in few digits
  img.info.date_obs = "2026-03-01T12:34:56.789";
  img.info.exposure_s = 1.0 / 3.0;
  img.info.attitude = Eigen::Quaterniond(0.5, -0.5, 0.5, std::sqrt(0.25));
  img.info.attitude = Eigen::Quaterniond(0.1, 0.2, 0.3, 0.4).normalized();
  img.info.saturation = 4095.0 * 16;
  img.info.bit_depth = 12;
  img.info.keywords["OBSERVER"] = "O'Brien";
  img.info.keywords["GAIN"] = "2.5";
  img.info.keywords["NFRAME"] = "42";
  img.info.keywords["COOLED"] = "T";
  img.info.keywords["LONGTEXT"] = std::string(100, 'x') + "end";
  img.info.keywords["BITPIX"] = "8";  // structural: must be ignored, not corrupt the file
  write_fits_u16(dir / "h.fits", img);
  const Image back = read_image(dir / "h.fits");
  EXPECT_EQ(back.data, img.data);
  ASSERT_TRUE(back.info.time_s);
  EXPECT_EQ(*back.info.time_s, 0.1 + 0.2);
  EXPECT_EQ(back.info.date_obs, img.info.date_obs);
  ASSERT_TRUE(back.info.exposure_s);
  EXPECT_EQ(*back.info.exposure_s, 1.0 / 3.0);
  ASSERT_TRUE(back.info.attitude);
  EXPECT_EQ(back.info.attitude->w(), img.info.attitude->w());
  EXPECT_EQ(back.info.attitude->x(), img.info.attitude->x());
  EXPECT_EQ(back.info.attitude->y(), img.info.attitude->y());
  EXPECT_EQ(back.info.attitude->z(), img.info.attitude->z());
  EXPECT_EQ(back.info.saturation, 65520.0);
  EXPECT_EQ(back.info.bit_depth, 12);
  EXPECT_EQ(back.info.keywords.at("OBSERVER"), "O'Brien");
  EXPECT_DOUBLE_EQ(std::stod(back.info.keywords.at("GAIN")), 2.5);
  EXPECT_EQ(back.info.keywords.at("NFRAME"), "42");
  EXPECT_EQ(back.info.keywords.at("COOLED"), "T");
  EXPECT_EQ(back.info.keywords.at("LONGTEXT"), img.info.keywords.at("LONGTEXT"));
  EXPECT_EQ(back.info.keywords.count("BITPIX"), 0u);
  EXPECT_EQ(back.info.keywords.count("BZERO"), 0u);
  EXPECT_EQ(back.info.keywords.count("TIME_S"), 0u);
}

TEST(FitsIo, WrittenFileFollowsFitsConventions) {
  // Check the file itself with cfitsio: BITPIX 16, BZERO 32768, and FITS pixel (1, 1) is our
  // bottom-left pixel (x=0, y=H-1), so DS9/astropy show it upright.
  const fs::path dir = scratch_dir();
  Image img(5, 4, 100.0f);
  img.at(0, 3) = 1234.0f;  // bottom-left
  img.at(3, 1) = 60000.0f;
  write_fits_u16(dir / "o.fits", img);
  fitsfile* f = nullptr;
  int status = 0;
  fits_open_file(&f, (dir / "o.fits").c_str(), READONLY, &status);
  int bitpix = 0;
  fits_get_img_type(f, &bitpix, &status);
  EXPECT_EQ(bitpix, 16);
  double bzero = 0;
  fits_read_key(f, TDOUBLE, "BZERO", &bzero, nullptr, &status);
  EXPECT_EQ(bzero, 32768.0);
  long fpix[2] = {1, 1};
  unsigned short v = 0;
  fits_read_pix(f, TUSHORT, fpix, 1, nullptr, &v, nullptr, &status);
  EXPECT_EQ(v, 1234);
  long fpix2[2] = {3 + 1, 4 - 1};  // (x + 1, H - y)
  fits_read_pix(f, TUSHORT, fpix2, 1, nullptr, &v, nullptr, &status);
  EXPECT_EQ(v, 60000);
  fits_close_file(f, &status);
  EXPECT_EQ(status, 0);
}

TEST(FitsIo, OrientationMarkerSurvives) {
  const fs::path dir = scratch_dir();
  Image img(7, 5, 10.0f);
  img.at(3, 1) = 5000.0f;
  write_fits_u16(dir / "m.fits", img);
  Image back = read_image(dir / "m.fits");
  write_fits_u16(dir / "m2.fits", back);
  back = read_image(dir / "m2.fits");
  EXPECT_EQ(back.at(3, 1), 5000.0f);
  EXPECT_EQ(back.at(3, 3), 10.0f);
}

TEST(FitsIo, Reads8BitAnd32BitAndSignedIntegers) {
  const fs::path dir = scratch_dir();
  std::vector<unsigned char> u8 = {0, 1, 2, 255, 128, 7};
  write_raw_fits(dir / "b.fits", BYTE_IMG, TBYTE, 3, 2, u8);
  Image b = read_image(dir / "b.fits");
  ASSERT_EQ(b.width, 3);
  ASSERT_EQ(b.height, 2);
  EXPECT_EQ(b.data, (std::vector<float>{0, 1, 2, 255, 128, 7}));
  EXPECT_EQ(b.info.bit_depth, 8);
  EXPECT_EQ(b.info.saturation, 255.0);

  std::vector<int> i32 = {-100000, 0, 1 << 20, 16777216, 7, -1};
  write_raw_fits(dir / "l.fits", LONG_IMG, TINT, 2, 3, i32);
  Image l = read_image(dir / "l.fits");
  EXPECT_EQ(l.data, (std::vector<float>{-100000.0f, 0.0f, 1048576.0f, 16777216.0f, 7.0f, -1.0f}));
  EXPECT_EQ(l.info.bit_depth, 32);
  EXPECT_EQ(l.info.saturation, 2147483647.0);

  std::vector<short> s16 = {-32768, -1, 0, 32767};
  write_raw_fits(dir / "s.fits", SHORT_IMG, TSHORT, 4, 1, s16);
  Image s = read_image(dir / "s.fits");
  EXPECT_EQ(s.data, (std::vector<float>{-32768.0f, -1.0f, 0.0f, 32767.0f}));
  EXPECT_EQ(s.info.saturation, 32767.0);
}

TEST(FitsIo, ScaledIntegersHonourBscaleBzero) {
  // BITPIX 16 with BSCALE 0.5, BZERO 1000: stored integer n means 0.5 n + 1000.
  const fs::path dir = scratch_dir();
  std::vector<double> phys = {1000.0, 1000.5, 990.0, 17383.5};  // n = 0, 1, -20, 32767
  write_raw_fits(dir / "bs.fits", SHORT_IMG, TDOUBLE, 2, 2, phys, 0.5, 1000.0);
  Image img = read_image(dir / "bs.fits");
  EXPECT_EQ(img.data, (std::vector<float>{1000.0f, 1000.5f, 990.0f, 17383.5f}));
  EXPECT_DOUBLE_EQ(img.info.saturation, 32767 * 0.5 + 1000.0);
}

TEST(FitsIo, FloatAndDoubleImages) {
  const fs::path dir = scratch_dir();
  std::vector<float> f = {0.25f, -3.5f, 1e6f, 123.125f, 0.0f, 42.0f};
  write_raw_fits(dir / "f.fits", FLOAT_IMG, TFLOAT, 3, 2, f);
  Image a = read_image(dir / "f.fits");
  EXPECT_EQ(a.data, f);
  EXPECT_EQ(a.info.bit_depth, 32);
  EXPECT_EQ(a.info.saturation, static_cast<double>(FLT_MAX));

  std::vector<double> d = {0.5, 2.0, -7.75, 1e-3};
  write_raw_fits(dir / "d.fits", DOUBLE_IMG, TDOUBLE, 2, 2, d);
  Image b = read_image(dir / "d.fits");
  EXPECT_EQ(b.data, (std::vector<float>{0.5f, 2.0f, -7.75f, 1e-3f}));

  // Float data with BSCALE/BZERO (unusual but legal): physical = 2 * stored + 10.
  std::vector<float> phys = {10.0f, 12.0f, 20.0f, 0.0f};
  write_raw_fits(dir / "fs.fits", FLOAT_IMG, TFLOAT, 2, 2, phys, 2.0, 10.0);
  Image c = read_image(dir / "fs.fits");
  EXPECT_EQ(c.data, phys);
  // ... and the stored values really are (phys - 10) / 2:
  fitsfile* ff = nullptr;
  int status = 0;
  fits_open_file(&ff, (dir / "fs.fits").c_str(), READONLY, &status);
  fits_set_bscale(ff, 1.0, 0.0, &status);
  float raw[4];
  fits_read_img(ff, TFLOAT, 1, 4, nullptr, raw, nullptr, &status);
  fits_close_file(ff, &status);
  ASSERT_EQ(status, 0);
  EXPECT_EQ(raw[0], 5.0f);  // FITS row 1 = our bottom row (phys 20, 0) -> (5, -5)
  EXPECT_EQ(raw[1], -5.0f);
}

TEST(FitsIo, NanPixelsAreRefusedNamingTheFile) {
  const fs::path dir = scratch_dir();
  std::vector<float> f = {1.0f, std::numeric_limits<float>::quiet_NaN(), 3.0f, 4.0f};
  write_raw_fits(dir / "nan.fits", FLOAT_IMG, TFLOAT, 2, 2, f);
  try {
    read_image(dir / "nan.fits");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("nan.fits"), std::string::npos) << m;
    EXPECT_NE(m.find("NaN"), std::string::npos) << m;
    EXPECT_NE(m.find("x=1, y=0"), std::string::npos) << m;
  }
}

TEST(FitsIo, BlankIntegerPixelsAreRefused) {
  const fs::path dir = scratch_dir();
  std::vector<short> v = {1, -999, 3, 4};
  write_raw_fits(dir / "blank.fits", SHORT_IMG, TSHORT, 2, 2, v);
  // Without a BLANK card -999 is an ordinary value.
  EXPECT_EQ(read_image(dir / "blank.fits").data[1], -999.0f);
  fitsfile* f = nullptr;
  int status = 0;
  fits_open_file(&f, (dir / "blank.fits").c_str(), READWRITE, &status);
  fits_write_key_lng(f, "BLANK", -999, nullptr, &status);
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0);
  try {
    read_image(dir / "blank.fits");
    FAIL() << "expected Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("x=1, y=0"), std::string::npos) << e.what();
  }
}

TEST(FitsIo, FindsImageInExtension) {
  const fs::path dir = scratch_dir();
  std::vector<unsigned short> v = {1, 2, 3, 4, 5, 6};
  write_raw_fits(dir / "ext.fits", USHORT_IMG, TUSHORT, 3, 2, v, 1.0, 0.0, true);
  Image img = read_image(dir / "ext.fits");
  EXPECT_EQ(img.width, 3);
  EXPECT_EQ(img.data, (std::vector<float>{1, 2, 3, 4, 5, 6}));
}

TEST(FitsIo, ReadsTileCompressedImages) {
  const fs::path dir = scratch_dir();
  const int w = 40, h = 30;
  std::vector<unsigned short> v(w * h);
  for (int i = 0; i < w * h; ++i) v[i] = static_cast<unsigned short>(40000 + i * 13 % 9000);
  v[1 * w + 3] = 65535;  // marker at (3, 1), top-first
  fitsfile* f = nullptr;
  int status = 0;
  fits_create_file(&f, ("!" + (dir / "rice.fits").string()).c_str(), &status);
  fits_set_compression_type(f, RICE_1, &status);
  long naxes[2] = {w, h};
  fits_create_img(f, USHORT_IMG, 2, naxes, &status);
  fits_write_key_dbl(f, "TIME_S", 2.5, -17, nullptr, &status);
  fits_write_key_str(f, "FILTER", "V", nullptr, &status);
  std::vector<unsigned short> fits_order(v.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) fits_order[(h - 1 - y) * w + x] = v[y * w + x];
  }
  fits_write_img(f, TUSHORT, 1, w * h, fits_order.data(), &status);
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0);
  Image img = read_image(dir / "rice.fits");
  ASSERT_EQ(img.width, w);
  ASSERT_EQ(img.height, h);
  for (int i = 0; i < w * h; ++i) ASSERT_EQ(img.data[i], v[i]) << i;
  EXPECT_EQ(img.at(3, 1), 65535.0f);
  EXPECT_EQ(img.info.time_s, 2.5);
  EXPECT_EQ(img.info.saturation, 65535.0);
  EXPECT_EQ(img.info.bit_depth, 16);
  EXPECT_EQ(img.info.keywords.at("FILTER"), "V");
  for (const auto& [k, value] : img.info.keywords) {
    EXPECT_NE(k.rfind("ZBITPIX", 0), 0u) << "tile-compression card leaked: " << k;
    EXPECT_NE(k.rfind("TFORM", 0), 0u) << "tile-compression card leaked: " << k;
  }
}

TEST(FitsIo, BadHeaderValuesAreErrors) {
  const fs::path dir = scratch_dir();
  write_fits_u16(dir / "ok.fits", Image(2, 2, 1.0f));
  fitsfile* f = nullptr;
  int status = 0;
  fits_open_file(&f, (dir / "ok.fits").c_str(), READWRITE, &status);
  fits_write_key_str(f, "TIME_S", "soon", nullptr, &status);
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0);
  EXPECT_THROW(read_image(dir / "ok.fits"), Error);

  Image q(2, 2, 1.0f);
  write_fits_u16(dir / "q.fits", q);
  fits_open_file(&f, (dir / "q.fits").c_str(), READWRITE, &status);
  fits_write_key_dbl(f, "Q0", 1.0, -5, nullptr, &status);  // Q0 without Q1..Q3
  fits_close_file(f, &status);
  ASSERT_EQ(status, 0);
  try {
    read_image(dir / "q.fits");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("Q0..Q3"), std::string::npos) << e.what();
  }
}

TEST(FitsIo, WriterRefusesEmptyNanAndMissingFolder) {
  const fs::path dir = scratch_dir();
  EXPECT_THROW(write_fits_u16(dir / "e.fits", Image()), Error);
  Image nan(2, 2, 1.0f);
  nan.at(1, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(write_fits_u16(dir / "n.fits", nan), Error);
  EXPECT_FALSE(fs::exists(dir / "n.fits"));
  EXPECT_THROW(write_fits_u16(dir / "missing" / "x.fits", Image(2, 2)), Error);
  // Overwriting an existing file works (atomic replace), and leaves no temporary behind.
  write_fits_u16(dir / "w.fits", Image(2, 2, 1.0f));
  write_fits_u16(dir / "w.fits", Image(3, 1, 2.0f));
  EXPECT_EQ(read_image(dir / "w.fits").width, 3);
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
}

TEST(FitsIo, PathsWithBracketsAreNotFitsFilterSyntax) {
  // cfitsio's extended file name syntax would read "a[1].fits" as HDU 1 of "a"; we must not.
  const fs::path dir = scratch_dir();
  write_fits_u16(dir / "a[1].fits", Image(2, 3, 7.0f));
  Image img = read_image(dir / "a[1].fits");
  EXPECT_EQ(img.height, 3);
  EXPECT_EQ(img.data[0], 7.0f);
}

}  // namespace
}  // namespace startrail
