#include "startrail/geometry/time.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {

double julian_date_from_utc(const UtcTime& t) {
  // Fliegel–Van Flandern style, valid for the Gregorian calendar.
  int y = t.year, m = t.month;
  if (m <= 2) {
    y -= 1;
    m += 12;
  }
  int a = y / 100;
  int b = 2 - a + a / 4;
  double day_fraction = (t.hour + (t.minute + t.second / 60.0) / 60.0) / 24.0;
  return std::floor(365.25 * (y + 4716)) + std::floor(30.6001 * (m + 1)) + t.day + b - 1524.5 +
         day_fraction;
}

UtcTime utc_from_julian_date(double jd) {
  double z = std::floor(jd + 0.5);
  double f = jd + 0.5 - z;
  double alpha = std::floor((z - 1867216.25) / 36524.25);
  double a = z + 1 + alpha - std::floor(alpha / 4);
  double b = a + 1524;
  double c = std::floor((b - 122.1) / 365.25);
  double d = std::floor(365.25 * c);
  double e = std::floor((b - d) / 30.6001);
  UtcTime t;
  t.day = static_cast<int>(b - d - std::floor(30.6001 * e));
  t.month = static_cast<int>(e < 14 ? e - 1 : e - 13);
  t.year = static_cast<int>(t.month > 2 ? c - 4716 : c - 4715);
  double secs = f * kSecondsPerDay;
  t.hour = static_cast<int>(secs / 3600);
  secs -= t.hour * 3600.0;
  t.minute = static_cast<int>(secs / 60);
  t.second = secs - t.minute * 60.0;
  if (t.second < 0) t.second = 0;
  return t;
}

UtcTime parse_iso8601(const std::string& text) {
  UtcTime t;
  t.hour = 0;
  int n = 0;
  int consumed = 0;
  n = std::sscanf(text.c_str(), "%4d-%2d-%2d%n", &t.year, &t.month, &t.day, &consumed);
  if (n != 3) throw Error(fmt::format("time '{}': expected ISO 8601 YYYY-MM-DDThh:mm:ss", text));
  std::string rest = text.substr(static_cast<std::size_t>(consumed));
  if (!rest.empty()) {
    if (rest[0] != 'T' && rest[0] != ' ')
      throw Error(fmt::format("time '{}': expected 'T' after the date", text));
    int c2 = 0;
    n = std::sscanf(rest.c_str() + 1, "%2d:%2d:%lf%n", &t.hour, &t.minute, &t.second, &c2);
    if (n != 3) throw Error(fmt::format("time '{}': expected hh:mm:ss after the date", text));
    std::string tail = rest.substr(1 + static_cast<std::size_t>(c2));
    if (!(tail.empty() || tail == "Z" || tail == "+00:00"))
      throw Error(fmt::format("time '{}': only UTC ('Z') is supported, got '{}'", text, tail));
  }
  if (t.month < 1 || t.month > 12 || t.day < 1 || t.day > 31 || t.hour < 0 || t.hour > 23 ||
      t.minute < 0 || t.minute > 59 || !(t.second >= 0 && t.second < 61))
    throw Error(fmt::format("time '{}': field out of range", text));
  static const int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (t.year % 4 == 0 && t.year % 100 != 0) || t.year % 400 == 0;
  const int days = kDays[t.month - 1] + (t.month == 2 && leap ? 1 : 0);
  if (t.day > days)
    throw Error(fmt::format("time '{}': {:04d}-{:02d} has {} days, not {}", text, t.year, t.month,
                            days, t.day));
  return t;
}

std::string format_iso8601(const UtcTime& t, int decimals) {
  // Round the time of day as a whole, so 59.9996 s prints as the next minute (carrying into
  // the hour and the date), never as "60.000".
  decimals = std::clamp(decimals, 0, 9);
  const long long units = static_cast<long long>(std::llround(std::pow(10.0, decimals)));
  const long long day_units = 86400LL * units;
  long long tod = std::llround(((t.hour * 60.0 + t.minute) * 60.0 + t.second) * double(units));
  UtcTime d = t;
  if (tod >= day_units) {
    // Midnight of the next day is exact in Julian dates (x.5).
    UtcTime next =
        utc_from_julian_date(julian_date_from_utc({t.year, t.month, t.day, 0, 0, 0}) + 1.0);
    d.year = next.year;
    d.month = next.month;
    d.day = next.day;
    tod -= day_units;
  }
  const long long hour = tod / (3600 * units), minute = tod / (60 * units) % 60;
  const long long sec_units = tod % (60 * units);
  std::string sec = fmt::format("{:02d}", sec_units / units);
  if (decimals > 0) sec += fmt::format(".{:0{}d}", sec_units % units, decimals);
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{}Z", d.year, d.month, d.day, hour, minute,
                     sec);
}

double julian_epoch(double jd) { return 2000.0 + (jd - kJ2000JulianDate) / kDaysPerJulianYear; }

double julian_date_from_epoch(double epoch) {
  return kJ2000JulianDate + (epoch - 2000.0) * kDaysPerJulianYear;
}

double greenwich_mean_sidereal_time(double jd) {
  double t = (jd - kJ2000JulianDate) / 36525.0;
  double gmst_sec =
      67310.54841 + (876600.0 * 3600 + 8640184.812866) * t + 0.093104 * t * t - 6.2e-6 * t * t * t;
  double rad = std::fmod(gmst_sec / 240.0 * kDegToRad, 2 * kPi);
  if (rad < 0) rad += 2 * kPi;
  return rad;
}

}  // namespace startrail
