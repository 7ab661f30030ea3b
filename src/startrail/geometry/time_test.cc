#include "startrail/geometry/time.h"

#include <gtest/gtest.h>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

TEST(Time, JulianDatesOfKnownInstants) {
  EXPECT_DOUBLE_EQ(julian_date_from_utc({2000, 1, 1, 12, 0, 0}), 2451545.0);
  // Meeus, Astronomical Algorithms, example 7.a: 1957 Oct 4.81 = JD 2436116.31.
  EXPECT_NEAR(julian_date_from_utc({1957, 10, 4, 19, 26, 24}), 2436116.31, 1e-6);
  EXPECT_DOUBLE_EQ(julian_date_from_utc({2016, 7, 2, 0, 0, 0}), 2457571.5);
  EXPECT_DOUBLE_EQ(
      julian_date_from_utc({1991, 4, 2, 13, 30, 0}) - julian_date_from_utc({1991, 4, 2, 0, 0, 0}),
      13.5 / 24);
}

TEST(Time, CalendarRoundTrip) {
  UtcTime t{2019, 7, 29, 20, 47, 26.25};
  UtcTime back = utc_from_julian_date(julian_date_from_utc(t));
  EXPECT_EQ(back.year, 2019);
  EXPECT_EQ(back.month, 7);
  EXPECT_EQ(back.day, 29);
  EXPECT_EQ(back.hour, 20);
  EXPECT_EQ(back.minute, 47);
  EXPECT_NEAR(back.second, 26.25, 1e-4);
}

TEST(Time, Iso8601) {
  UtcTime t = parse_iso8601("2016-07-12T03:04:05.5Z");
  EXPECT_EQ(t.year, 2016);
  EXPECT_EQ(t.day, 12);
  EXPECT_EQ(t.minute, 4);
  EXPECT_DOUBLE_EQ(t.second, 5.5);
  EXPECT_EQ(format_iso8601(t), "2016-07-12T03:04:05.500Z");
  EXPECT_EQ(parse_iso8601("2016-07-12").hour, 0);
  // Rounding carries into the minute, hour and date instead of printing 60 s.
  EXPECT_EQ(format_iso8601({2016, 7, 2, 9, 59, 59.9996}), "2016-07-02T10:00:00.000Z");
  EXPECT_EQ(format_iso8601({2016, 12, 31, 23, 59, 59.9999}), "2017-01-01T00:00:00.000Z");
  EXPECT_EQ(format_iso8601({2016, 7, 2, 9, 5, 7.25}, 0), "2016-07-02T09:05:07Z");
  EXPECT_THROW(parse_iso8601("yesterday"), Error);
  EXPECT_THROW(parse_iso8601("2016-13-01T00:00:00"), Error);
  EXPECT_THROW(parse_iso8601("2016-07-01T00:00:00+08:00"), Error);
  // Impossible dates are refused, never rolled over into the next month.
  EXPECT_THROW(parse_iso8601("2016-02-30T00:00:00Z"), Error);
  EXPECT_THROW(parse_iso8601("2015-02-29T00:00:00Z"), Error);
  EXPECT_THROW(parse_iso8601("1900-02-29"), Error);
  EXPECT_THROW(parse_iso8601("2016-04-31"), Error);
  EXPECT_EQ(parse_iso8601("2016-02-29").day, 29);
  EXPECT_EQ(parse_iso8601("2000-02-29").day, 29);
  EXPECT_EQ(parse_iso8601("2016-12-31T23:59:60Z").day, 31);  // leap second
}

TEST(Time, Epochs) {
  EXPECT_DOUBLE_EQ(julian_epoch(kJ2000JulianDate), 2000.0);
  // The Hipparcos epoch J1991.25 is JD 2448349.0625.
  EXPECT_NEAR(julian_date_from_epoch(1991.25), 2448349.0625, 1e-9);
}

TEST(Time, SiderealTimeAtJ2000) {
  // GMST at 2000-01-01 12:00 UT1 is 280.46061837° (IAU 1982 expression at T = 0).
  EXPECT_NEAR(greenwich_mean_sidereal_time(kJ2000JulianDate) * kRadToDeg, 280.46061837, 1e-6);
}

}  // namespace
}  // namespace startrail
