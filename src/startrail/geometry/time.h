#pragma once
// Time scales and epochs. UTC calendar dates ↔ Julian date (days). Leap seconds are not
// modelled: a Julian date here is "UTC days", accurate to the ~1 min TT−UTC offset, which is
// far below what proper motion (mas/yr) or orbit propagation over minutes needs.
#include <string>

namespace startrail {

constexpr double kJ2000JulianDate = 2451545.0;  // 2000-01-01T12:00:00 TT
constexpr double kSecondsPerDay = 86400.0;
constexpr double kDaysPerJulianYear = 365.25;

struct UtcTime {
  int year = 2000, month = 1, day = 1, hour = 12, minute = 0;
  double second = 0;
};

// Gregorian calendar (valid for years 1583+).
double julian_date_from_utc(const UtcTime& t);
UtcTime utc_from_julian_date(double jd);
// ISO 8601 "YYYY-MM-DDThh:mm:ss[.fff][Z]" (also a space instead of 'T', or just a date).
// Throws Error on malformed text or out-of-range fields.
UtcTime parse_iso8601(const std::string& text);
std::string format_iso8601(const UtcTime& t, int decimals = 3);
// Julian epoch, e.g. 2000.0 at J2000, 1991.25 at the Hipparcos epoch.
double julian_epoch(double jd);
double julian_date_from_epoch(double julian_epoch_years);
// Greenwich mean sidereal time, radians in [0, 2π) (IAU 1982, UT1 ≈ UTC).
double greenwich_mean_sidereal_time(double jd);

}  // namespace startrail
