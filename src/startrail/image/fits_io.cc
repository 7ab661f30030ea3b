// FITS reading and writing with cfitsio. See image_io.h for the orientation convention:
// our (x, y) <-> FITS 1-based pixel (x + 1, H - y); FITS row 1 is our bottom row.
#include <fitsio.h>
#include <fmt/format.h>

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <set>
#include <string_view>

#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/image/fits_direct.h"
#include "startrail/image/fits_header.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {

// cfitsio's text for `status` plus the messages on its error stack.
std::string fits_message(int status) {
  char text[FLEN_STATUS] = {0};
  fits_get_errstatus(status, text);
  std::string out = text;
  char msg[FLEN_ERRMSG];
  int count = 0;
  while (fits_read_errmsg(msg) != 0) {
    if (count++ < 3 && msg[0] != '\0') {
      out += "; ";
      out += msg;
    }
  }
  return out;
}

[[noreturn]] void throw_fits(const fs::path& path, const std::string& what, int status) {
  throw Error(fmt::format("'{}': {}: cfitsio error {}: {}", path.string(), what, status,
                          fits_message(status)));
}

struct FitsCloser {
  fitsfile* f = nullptr;
  ~FitsCloser() {
    if (f) {
      int s = 0;
      fits_close_file(f, &s);
    }
  }
};

// Cards startrail writes itself (never copied from info.keywords).
bool is_startrail_card(const std::string& key) {
  static const std::set<std::string> kOwn = {"TIME_S", "DATE-OBS", "EXPTIME",  "Q0",      "Q1",
                                             "Q2",     "Q3",       "SATURATE", "BITDEPTH"};
  return kOwn.count(key) > 0;
}

// The header's cards as cfitsio reads them (long strings assembled), then interpreted.
void read_header(const fs::path& path, fitsfile* f, bool compressed, FrameInfo& info,
                 bool& have_saturate, bool& have_bitdepth) {
  int status = 0;
  int nkeys = 0;
  fits_get_hdrspace(f, &nkeys, nullptr, &status);
  if (status) throw_fits(path, "reading the header", status);
  std::vector<detail::FitsCard> cards(static_cast<std::size_t>(nkeys));
  for (int i = 1; i <= nkeys; ++i) {
    char name[FLEN_KEYWORD] = {0}, value[FLEN_VALUE] = {0}, comment[FLEN_COMMENT] = {0};
    fits_read_keyn(f, i, name, value, comment, &status);
    if (status) throw_fits(path, fmt::format("reading header card {}", i), status);
    detail::FitsCard& card = cards[static_cast<std::size_t>(i - 1)];
    card.name = name;
    card.value = value;
    std::string text;
    if (detail::fits_unquote(value, text) && !text.empty() && text.back() == '&') {
      // Long string continued on CONTINUE cards: let cfitsio assemble it.
      char* longstr = nullptr;
      int s = 0;
      fits_read_key_longstr(f, name, &longstr, nullptr, &s);
      if (s == 0 && longstr) card.long_text = std::string(longstr);
      if (longstr) fits_free_memory(longstr, &s);
      fits_clear_errmsg();
    }
  }
  detail::apply_fits_cards(path, cards, compressed, info, have_saturate, have_bitdepth);
}

// The pixels of an uncompressed BITPIX 16 image without a BLANK card (the common sensor
// frame, and what write_fits_u16 writes), read with one fread of the data block and
// converted here: raw·BSCALE + BZERO as cfitsio computes it for TFLOAT (in double, then
// rounded to float), bottom row first. cfitsio's per-row reads cost ~4× more (measured in
// bench_image BM_ReadFits1024). Returns false (image untouched) when this path does not
// apply; the caller then reads through cfitsio.
bool read_int16_direct(const fs::path& path, fitsfile* f, Image& image) {
  int status = 0;
  LONGLONG blank = 0;
  fits_read_key(f, TLONGLONG, "BLANK", &blank, nullptr, &status);
  fits_clear_errmsg();
  if (status == 0) return false;  // undefined pixels: cfitsio's NaN handling
  status = 0;
  double bscale = 1.0, bzero = 0.0;
  fits_read_key(f, TDOUBLE, "BSCALE", &bscale, nullptr, &status);
  if (status) bscale = 1.0;
  status = 0;
  fits_read_key(f, TDOUBLE, "BZERO", &bzero, nullptr, &status);
  if (status) bzero = 0.0;
  status = 0;
  fits_clear_errmsg();
  LONGLONG head = 0, data_start = 0, data_end = 0;
  fits_get_hduaddrll(f, &head, &data_start, &data_end, &status);
  if (status) return false;
  const std::size_t w = static_cast<std::size_t>(image.width);
  const std::size_t h = static_cast<std::size_t>(image.height);
  thread_local std::vector<std::uint8_t> raw;  // reused across frames: no page faults
  raw.resize(2 * w * h);
  std::FILE* in = std::fopen(path.c_str(), "rb");
  if (!in) return false;
  // A file cut inside its last 2880-byte block is refused by cfitsio: leave it to cfitsio.
  const bool complete =
      std::fseek(in, 0, SEEK_END) == 0 && std::ftell(in) >= static_cast<long>(data_end);
  const bool ok = complete && std::fseek(in, static_cast<long>(data_start), SEEK_SET) == 0 &&
                  std::fread(raw.data(), 1, raw.size(), in) == raw.size();
  std::fclose(in);
  if (!ok) return false;
  image.data.resize(w * h);
  // Integer offsets with unit scale (BZERO 32768 for unsigned data) are exact in int32/float.
  const bool integer_offset = bscale == 1.0 && bzero == std::round(bzero) && std::abs(bzero) < 1e7;
  const auto offset = static_cast<std::int32_t>(integer_offset ? bzero : 0.0);
  for (std::size_t j = 0; j < h; ++j) {  // FITS row j (0-based, bottom first) -> y = h-1-j
    const std::uint8_t* src = raw.data() + 2 * w * j;
    float* dst = image.data.data() + (h - 1 - j) * w;
    if (integer_offset) {
      for (std::size_t x = 0; x < w; ++x) {
        const auto v = static_cast<std::int16_t>((src[2 * x] << 8) | src[2 * x + 1]);
        dst[x] = static_cast<float>(v + offset);
      }
    } else {
      for (std::size_t x = 0; x < w; ++x) {
        const auto v = static_cast<std::int16_t>((src[2 * x] << 8) | src[2 * x + 1]);
        dst[x] = static_cast<float>(v * bscale + bzero);
      }
    }
  }
  return true;
}

}  // namespace

namespace detail {

Image read_fits(const fs::path& path) {
  Image image;
  if (read_fits_direct(path, image)) return image;
  return read_fits_cfitsio(path);
}

Image read_fits_cfitsio(const fs::path& path) {
  FitsCloser file;
  int status = 0;
  fits_open_diskfile(&file.f, path.c_str(), READONLY, &status);
  if (status) {
    file.f = nullptr;
    throw_fits(path, "cannot open as FITS", status);
  }
  int nhdu = 0;
  fits_get_num_hdus(file.f, &nhdu, &status);
  if (status) throw_fits(path, "counting HDUs", status);
  int bitpix = 0;
  LONGLONG naxes[9] = {0};
  int found = 0;
  for (int h = 1; h <= nhdu && !found; ++h) {
    int type = 0;
    fits_movabs_hdu(file.f, h, &type, &status);
    if (status) throw_fits(path, fmt::format("moving to HDU {}", h), status);
    if (type != IMAGE_HDU) continue;
    int naxis = 0;
    fits_get_img_dim(file.f, &naxis, &status);
    if (status) throw_fits(path, fmt::format("reading HDU {} dimensions", h), status);
    if (naxis < 2 || naxis > 9) continue;
    fits_get_img_paramll(file.f, 9, &bitpix, &naxis, naxes, &status);
    if (status) throw_fits(path, fmt::format("reading HDU {} dimensions", h), status);
    bool flat = true;
    for (int a = 2; a < naxis; ++a) flat = flat && naxes[a] == 1;
    if (flat && naxes[0] > 0 && naxes[1] > 0) found = h;
  }
  if (!found) {
    throw Error(
        fmt::format("'{}': no HDU holds a 2-D image (checked {} HDU(s))", path.string(), nhdu));
  }
  check_image_size(path, naxes[0], naxes[1]);
  int compressed = fits_is_compressed_image(file.f, &status);
  if (status) throw_fits(path, "reading the header", status);

  if (!compressed) {
    // Refuse a file too short for its data before allocating the image.
    LONGLONG head = 0, data_start = 0, data_end = 0;
    fits_get_hduaddrll(file.f, &head, &data_start, &data_end, &status);
    if (status) throw_fits(path, "locating the image data", status);
    std::error_code ec;
    const auto size = static_cast<LONGLONG>(fs::file_size(path, ec));
    const LONGLONG need = naxes[0] * naxes[1] * (std::abs(bitpix) / 8);
    if (!ec && data_start + need > size) {
      throw Error(
          fmt::format("'{}': truncated FITS file: the {} x {} image needs {} data bytes "
                      "from byte {}, but the file has {} bytes",
                      path.string(), naxes[0], naxes[1], need, data_start, size));
    }
  }
  const int w = static_cast<int>(naxes[0]);
  const int h = static_cast<int>(naxes[1]);
  Image image;
  bool have_saturate = false, have_bitdepth = false;
  read_header(path, file.f, compressed != 0, image.info, have_saturate, have_bitdepth);
  if (!have_bitdepth) image.info.bit_depth = std::abs(bitpix);
  if (!have_saturate) {
    double bscale = 1.0, bzero = 0.0;
    if (bitpix > 0) {
      int s = 0;
      fits_read_key(file.f, TDOUBLE, "BSCALE", &bscale, nullptr, &s);
      if (s) bscale = 1.0;
      s = 0;
      fits_read_key(file.f, TDOUBLE, "BZERO", &bzero, nullptr, &s);
      if (s) bzero = 0.0;
      fits_clear_errmsg();
    }
    image.info.saturation = detail::fits_default_saturation(bitpix, bscale, bzero);
  }

  image.width = w;
  image.height = h;
  if (!compressed && bitpix == 16 && read_int16_direct(path, file.f, image)) return image;
  image.data.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));  // rows read below
  // Integer images with a BLANK card: undefined pixels come back as NaN and are refused
  // below, like NaN in float images.
  float nulval = std::numeric_limits<float>::quiet_NaN();
  int anynul = 0;
  bool any_blank = false;
  // FITS row j (1-based, bottom first) -> our row y = h - j.
  for (int j = 1; j <= h; ++j) {
    float* row = image.data.data() + static_cast<std::size_t>(h - j) * static_cast<std::size_t>(w);
    const LONGLONG first = static_cast<LONGLONG>(j - 1) * w + 1;
    fits_read_img(file.f, TFLOAT, first, w, &nulval, row, &anynul, &status);
    if (status) throw_fits(path, fmt::format("reading image row {} of {}", j, h), status);
    any_blank = any_blank || anynul != 0;
  }
  if (bitpix < 0 || any_blank) check_finite(path, image);
  return image;
}

}  // namespace detail

namespace {
void put_double(const fs::path& path, fitsfile* f, const char* key, double v, const char* comment,
                int& status) {
  if (!std::isfinite(v)) {
    throw Error(fmt::format("cannot write '{}': header value {} = {} is not finite", path.string(),
                            key, v));
  }
  fits_write_key_dbl(f, key, v, -17, comment, &status);
}

void put_keyword(fitsfile* f, const std::string& key, const std::string& value, int& status) {
  char* k = const_cast<char*>(key.c_str());
  if (value == "T" || value == "F") {
    int b = value == "T";
    fits_write_key_log(f, k, b, nullptr, &status);
    return;
  }
  double d = 0;
  if (detail::parse_fits_number(value, d)) {
    const bool integer = value.find_first_of(".eEdD") == std::string::npos;
    char* end = nullptr;
    errno = 0;
    long long ll = std::strtoll(value.c_str(), &end, 10);
    if (integer && errno == 0 && end == value.c_str() + value.size()) {
      fits_write_key_lng(f, k, ll, nullptr, &status);
    } else {
      fits_write_key_dbl(f, k, d, -17, nullptr, &status);
    }
    return;
  }
  fits_write_key_longstr(f, k, value.c_str(), nullptr, &status);
}
}  // namespace

void write_fits_u16(const fs::path& path, const Image& image) {
  if (image.empty() || image.width < 1 || image.height < 1) {
    throw Error(fmt::format("cannot write '{}': the image is empty", path.string()));
  }
  if (image.data.size() !=
      static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
    throw Error(fmt::format("cannot write '{}': image data size {} != {} x {}", path.string(),
                            image.data.size(), image.width, image.height));
  }
  const std::size_t w = static_cast<std::size_t>(image.width);
  const std::size_t h = static_cast<std::size_t>(image.height);
  std::vector<unsigned short> pixels(w * h);
  for (std::size_t y = 0; y < h; ++y) {
    const float* src = image.data.data() + y * w;
    unsigned short* dst = pixels.data() + (h - 1 - y) * w;  // FITS row 1 = our bottom row
    for (std::size_t x = 0; x < w; ++x) {
      const float v = src[x];
      if (std::isnan(v)) {
        throw Error(
            fmt::format("cannot write '{}': pixel (x={}, y={}) is NaN", path.string(), x, y));
      }
      const float c = v <= 0.0f ? 0.0f : (v >= 65535.0f ? 65535.0f : v);
      dst[x] = static_cast<unsigned short>(std::lround(c));
    }
  }

  AtomicFile out(path);
  std::error_code ec;
  fs::remove(out.path(), ec);
  FitsCloser file;
  int status = 0;
  fits_create_diskfile(&file.f, out.path().c_str(), &status);
  if (status) {
    file.f = nullptr;
    throw_fits(path, "cannot create FITS file", status);
  }
  long naxes[2] = {image.width, image.height};
  fits_create_img(file.f, USHORT_IMG, 2, naxes, &status);
  const FrameInfo& info = image.info;
  if (info.time_s) {
    put_double(path, file.f, "TIME_S", *info.time_s, "[s] mid-exposure time from data set start",
               status);
  }
  if (info.date_obs) {
    fits_write_key_str(file.f, "DATE-OBS", info.date_obs->c_str(), "UTC of mid-exposure", &status);
  }
  if (info.exposure_s) {
    put_double(path, file.f, "EXPTIME", *info.exposure_s, "[s] exposure time", status);
  }
  if (info.attitude) {
    const Eigen::Quaterniond& q = *info.attitude;
    const double c[4] = {q.w(), q.x(), q.y(), q.z()};
    const char* keys[4] = {"Q0", "Q1", "Q2", "Q3"};
    for (int i = 0; i < 4; ++i) {
      put_double(path, file.f, keys[i], c[i],
                 i == 0 ? "attitude ICRS->sensor, Hamilton scalar-first" : "attitude", status);
    }
  }
  put_double(path, file.f, "SATURATE", info.saturation, "[ADU] saturation level", status);
  fits_write_key_lng(file.f, "BITDEPTH", info.bit_depth, "significant bits of sensor data",
                     &status);
  if (status) throw_fits(path, "writing header", status);
  for (const auto& [key, value] : info.keywords) {
    if (detail::is_structural_fits_key(key, false) || is_startrail_card(key) ||
        key.rfind("NAXIS", 0) == 0) {
      continue;
    }
    put_keyword(file.f, key, value, status);
    if (status) throw_fits(path, fmt::format("writing header card '{}'", key), status);
  }
  fits_write_img(file.f, TUSHORT, 1, static_cast<LONGLONG>(w * h), pixels.data(), &status);
  if (status) throw_fits(path, "writing pixels", status);
  fitsfile* f = file.f;
  file.f = nullptr;
  fits_close_file(f, &status);
  if (status) throw_fits(path, "closing file", status);
  out.commit();
}

}  // namespace startrail
