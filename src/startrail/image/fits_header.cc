// FITS header cards -> FrameInfo (see fits_header.h).
#include "startrail/image/fits_header.h"

#include <fmt/format.h>

#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <set>

#include "startrail/core/error.h"

namespace startrail::detail {
namespace fs = std::filesystem;

std::string fits_trim(std::string_view s) {
  std::size_t b = 0, e = s.size();
  while (b < e && s[b] == ' ') ++b;
  while (e > b && s[e - 1] == ' ') --e;
  return std::string(s.substr(b, e - b));
}

bool fits_unquote(const std::string& value, std::string& out) {
  std::string v = fits_trim(value);
  if (v.size() < 2 || v.front() != '\'') return false;
  out.clear();
  for (std::size_t i = 1; i < v.size(); ++i) {
    if (v[i] == '\'') {
      if (i + 1 < v.size() && v[i + 1] == '\'') {
        out += '\'';
        ++i;
      } else {
        break;
      }
    } else {
      out += v[i];
    }
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return true;
}

bool parse_fits_number(const std::string& text, double& out) {
  std::string t = fits_trim(text);
  if (t.empty()) return false;
  for (char& c : t) {
    if (c == 'D' || c == 'd') c = 'E';
  }
  char* end = nullptr;
  errno = 0;
  out = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size() && errno == 0 && std::isfinite(out);
}

bool is_structural_fits_key(const std::string& key, bool compressed) {
  static const std::set<std::string> kSkip = {
      "",         "SIMPLE",   "BITPIX",  "NAXIS",   "EXTEND",   "BZERO",   "BSCALE",
      "BLANK",    "XTENSION", "PCOUNT",  "GCOUNT",  "END",      "COMMENT", "HISTORY",
      "CONTINUE", "CHECKSUM", "DATASUM", "EXTNAME", "LONGSTRN", "TFIELDS", "THEAP"};
  if (kSkip.count(key)) return true;
  if (key.rfind("NAXIS", 0) == 0) return true;
  if (compressed) {
    if (key.rfind("TTYPE", 0) == 0 || key.rfind("TFORM", 0) == 0 || key.rfind("TUNIT", 0) == 0 ||
        key.rfind("TDIM", 0) == 0) {
      return true;
    }
    static const char* kZ[] = {"ZIMAGE",   "ZCMPTYPE", "ZBITPIX",  "ZNAXIS",  "ZTILE",
                               "ZNAME",    "ZVAL",     "ZQUANTIZ", "ZDITHER", "ZSIMPLE",
                               "ZEXTEND",  "ZBLOCKED", "ZTENSION", "ZPCOUNT", "ZGCOUNT",
                               "ZHECKSUM", "ZDATASUM", "ZSCALE",   "ZZERO",   "ZBLANK"};
    for (const char* z : kZ) {
      if (key.rfind(z, 0) == 0) return true;
    }
  }
  return false;
}

namespace {
double card_number(const fs::path& path, const std::string& key, const std::string& value) {
  double v = 0;
  if (!parse_fits_number(value, v)) {
    throw Error(fmt::format("'{}': header card {}: expected a finite number, got '{}'",
                            path.string(), key, fits_trim(value)));
  }
  return v;
}
}  // namespace

void apply_fits_cards(const fs::path& path, const std::vector<FitsCard>& cards, bool compressed,
                      FrameInfo& info, bool& have_saturate, bool& have_bitdepth) {
  double q[4] = {0, 0, 0, 0};
  bool have_q[4] = {false, false, false, false};
  for (const FitsCard& card : cards) {
    const std::string& key = card.name;
    const std::string& value = card.value;
    if (is_structural_fits_key(key, compressed)) continue;
    std::string text;
    const bool is_string = fits_unquote(value, text);
    if (is_string && card.long_text) text = *card.long_text;
    if (key == "TIME_S") {
      info.time_s = card_number(path, key, value);
    } else if (key == "EXPTIME") {
      info.exposure_s = card_number(path, key, value);
    } else if (key == "DATE-OBS") {
      info.date_obs = is_string ? text : fits_trim(value);
    } else if (key == "SATURATE") {
      info.saturation = card_number(path, key, value);
      have_saturate = true;
    } else if (key == "BITDEPTH") {
      double b = card_number(path, key, value);
      if (b < 1 || b > 64 || b != std::floor(b)) {
        throw Error(fmt::format("'{}': header card BITDEPTH: expected an integer 1..64, got '{}'",
                                path.string(), fits_trim(value)));
      }
      info.bit_depth = static_cast<int>(b);
      have_bitdepth = true;
    } else if (key.size() == 2 && key[0] == 'Q' && key[1] >= '0' && key[1] <= '3') {
      const int k = key[1] - '0';
      q[k] = card_number(path, key, value);
      have_q[k] = true;
    } else {
      info.keywords[key] = is_string ? text : fits_trim(value);
    }
  }
  const int nq = have_q[0] + have_q[1] + have_q[2] + have_q[3];
  if (nq == 4) {
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(n > 0.5 && n < 2.0)) {
      throw Error(
          fmt::format("'{}': header cards Q0..Q3 ({}, {}, {}, {}) are not a unit "
                      "quaternion",
                      path.string(), q[0], q[1], q[2], q[3]));
    }
    info.attitude = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  } else if (nq != 0) {
    throw Error(
        fmt::format("'{}': header has {} of the attitude cards Q0..Q3; expected all four "
                    "or none",
                    path.string(), nq));
  }
}

double fits_default_saturation(int bitpix, double bscale, double bzero) {
  double lo = 0, hi = 0;
  switch (bitpix) {
    case 8:
      lo = 0.0, hi = 255.0;
      break;
    case 16:
      lo = -32768.0, hi = 32767.0;
      break;
    case 32:
      lo = -2147483648.0, hi = 2147483647.0;
      break;
    case 64:
      lo = -9223372036854775807.0, hi = 9223372036854775807.0;
      break;
    default:
      return FLT_MAX;
  }
  return (bscale >= 0 ? hi : lo) * bscale + bzero;
}

}  // namespace startrail::detail
