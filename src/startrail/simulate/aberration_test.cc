#include "startrail/simulate/aberration.h"

#include <cmath>

#include <gtest/gtest.h>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"

namespace startrail {
namespace {

// Ecliptic longitude / latitude (degrees, J2000 ecliptic) of an ECI J2000 direction.
void ecliptic(const Eigen::Vector3d& v, double& lon_deg, double& lat_deg) {
  const double eps = kObliquityJ2000Deg * kDegToRad;
  const Eigen::Vector3d e(v.x(), std::cos(eps) * v.y() + std::sin(eps) * v.z(),
                          -std::sin(eps) * v.y() + std::cos(eps) * v.z());
  lon_deg = std::atan2(e.y(), e.x()) * kRadToDeg;
  lat_deg = std::asin(e.z() / e.norm()) * kRadToDeg;
}

// The equinox of date has moved by the general precession since J2000 (5028.8″ / century),
// so the apparent Sun at a solstice/equinox of date has J2000 longitude λ_date − p·T.
double precession_deg(double jd) { return 5028.796 / 3600.0 * (jd - kJ2000JulianDate) / 36525.0; }

double wrap180(double a) { return std::remainder(a, 360.0); }

TEST(Aberration, NinetyDegreesFromApexIsTwentyPointFiveArcsec) {
  // κ = 2πa / (c T √(1−e²)): a = 1 AU, sidereal year T = 365.25636 d, e = 0.0167086.
  const double speed = 2 * kPi * kAstronomicalUnitKm / (365.25636 * kSecondsPerDay) /
                       std::sqrt(1 - 0.0167086 * 0.0167086);  // 29.789 km/s
  const Eigen::Vector3d v(speed, 0, 0);
  const Eigen::Vector3d star(0, 1, 0);
  const Eigen::Vector3d app = aberrate(star, v);
  // Constant of aberration κ = v/c = 20.4955″ (IAU 1976 value 20.49552″).
  EXPECT_NEAR(angle_between(app, star) * kRadToArcsec, 20.4955, 1e-3);
  EXPECT_GT(app.x(), 0);  // displaced towards the apex
  EXPECT_NEAR(app.norm(), 1.0, 1e-15);
  EXPECT_NEAR(angle_between(aberrate_first_order(star, v), star) * kRadToArcsec, 20.4955, 1e-3);
}

TEST(Aberration, NoDisplacementAlongTheVelocity) {
  const Eigen::Vector3d v = Eigen::Vector3d(3, -4, 12).normalized() * 30.0;
  EXPECT_LT(angle_between(aberrate(v, v), v), 1e-15);
  EXPECT_LT(angle_between(aberrate(-v, v), -v), 1e-15);
  EXPECT_LT(angle_between(aberrate_first_order(v, v), v), 1e-15);
}

TEST(Aberration, MatchesRelativisticAngleFormula) {
  // cos θ' = (cos θ + β) / (1 + β cos θ), θ measured from the apex.
  const double speed = 37.5;  // Earth + satellite, worst case
  const double beta = speed / kSpeedOfLightKmS;
  const Eigen::Vector3d v(0, 0, speed);
  for (double theta_deg : {1.0, 10.0, 45.0, 90.0, 120.0, 170.0, 179.0}) {
    const double th = theta_deg * kDegToRad;
    const Eigen::Vector3d star(std::sin(th), 0, std::cos(th));
    const Eigen::Vector3d app = aberrate(star, v);
    const double expected = std::acos((std::cos(th) + beta) / (1 + beta * std::cos(th)));
    EXPECT_NEAR(std::atan2(app.x(), app.z()), expected, 1e-13) << theta_deg;
    EXPECT_NEAR(app.y(), 0.0, 1e-16);
    // First order: displacement β sin θ, differing by O(β²) ≈ 1e-8 rad.
    const Eigen::Vector3d app1 = aberrate_first_order(star, v);
    EXPECT_NEAR(angle_between(star, app1), beta * std::sin(th), 2e-8) << theta_deg;
    EXPECT_LT(angle_between(app, app1), 2e-8) << theta_deg;
  }
}

TEST(Aberration, RejectsBadInput) {
  EXPECT_THROW(aberrate(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0)), Error);
  EXPECT_THROW(aberrate(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(3e5, 0, 0)), Error);
  EXPECT_THROW(aberrate(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(std::nan(""), 0, 0)), Error);
  EXPECT_THROW(earth_velocity_km_s(std::nan("")), Error);
}

TEST(SunEphemeris, EquinoxAndSolsticeLongitudes) {
  struct Case {
    UtcTime when;
    double lon_of_date_deg;
  };
  // Published instants (UTC) of the 2020 March equinox and the 2021 solstices.
  for (const Case& c : {Case{{2020, 3, 20, 3, 50, 0}, 0.0}, Case{{2021, 6, 21, 3, 32, 0}, 90.0},
                        Case{{2021, 12, 21, 15, 59, 0}, 270.0}}) {
    const double jd = julian_date_from_utc(c.when);
    double lon = 0, lat = 0;
    ecliptic(sun_direction_eci(jd), lon, lat);
    EXPECT_NEAR(wrap180(lon - (c.lon_of_date_deg - precession_deg(jd))), 0.0, 0.015)
        << c.when.month;
    EXPECT_NEAR(lat, 0.0, 1e-9);
  }
  // June solstice: declination = +obliquity (23.44°) of date, ≈ 23.44 − tiny in J2000 axes.
  double ra = 0, dec = 0;
  unit_to_radec(sun_direction_eci(julian_date_from_utc({2021, 6, 21, 3, 32, 0})), ra, dec);
  EXPECT_NEAR(dec, 23.44, 0.01);
  // RA at the solstice in J2000 axes: 90° − p / cos ε (dα/dλ = 1/cos ε at λ = 90°).
  EXPECT_NEAR(ra,
              90.0 - precession_deg(julian_date_from_utc({2021, 6, 21, 3, 32, 0})) /
                         std::cos(kObliquityJ2000Deg * kDegToRad),
              0.015);
  EXPECT_NEAR(sun_right_ascension_deg(julian_date_from_utc({2021, 6, 21, 3, 32, 0})), ra, 1e-12);
}

TEST(SunEphemeris, PerihelionAndAphelionDistances) {
  // 2021 perihelion Jan 2 14 UTC, aphelion Jul 5 22 UTC; a = 1.000001 AU, e = 0.0167086.
  EXPECT_NEAR(sun_distance_au(julian_date_from_utc({2021, 1, 2, 14, 0, 0})), 0.98326, 1e-4);
  EXPECT_NEAR(sun_distance_au(julian_date_from_utc({2021, 7, 5, 22, 0, 0})), 1.01671, 1e-4);
}

TEST(EarthVelocity, SpeedsAtPerihelionAndAphelionFollowKepler) {
  // v = √(GM☉/a · (1 ± e)/(1 ∓ e)), GM☉ = 1.32712440018e11 km³/s², a = 1.00000261 AU.
  const double gm = 1.32712440018e11, a = 1.00000261 * kAstronomicalUnitKm, e = 0.0167086;
  const double vp = std::sqrt(gm / a * (1 + e) / (1 - e));  // 30.287 km/s
  const double va = std::sqrt(gm / a * (1 - e) / (1 + e));  // 29.291 km/s
  EXPECT_NEAR(earth_velocity_km_s(julian_date_from_utc({2021, 1, 2, 14, 0, 0})).norm(), vp, 0.03);
  EXPECT_NEAR(earth_velocity_km_s(julian_date_from_utc({2021, 7, 5, 22, 0, 0})).norm(), va, 0.03);
}

TEST(EarthVelocity, IsDerivativeOfPositionAndPointsToTheApex) {
  const double jd0 = julian_date_from_utc({2024, 1, 1, 0, 0, 0});
  double sum_kappa = 0;
  int n = 0;
  for (double d = 0; d < 365.25; d += 7.3) {
    const double jd = jd0 + d;
    const Eigen::Vector3d v = earth_velocity_km_s(jd);
    auto earth_pos_km = [](double t) {
      return Eigen::Vector3d(-sun_direction_eci(t) * sun_distance_au(t) * kAstronomicalUnitKm);
    };
    const double h = 0.01;  // days
    const Eigen::Vector3d v_fd =
        (earth_pos_km(jd + h) - earth_pos_km(jd - h)) / (2 * h * kSecondsPerDay);
    EXPECT_LT((v_fd - v).norm(), 1e-6 * v.norm()) << d;
    // Perpendicular to the Sun line to within the flight-path angle (≤ e rad ≈ 0.96°).
    EXPECT_LT(std::abs(angle_between(v, sun_direction_eci(jd)) * kRadToDeg - 90.0), 0.97) << d;
    // In the ecliptic, 90° west of the Sun (the apex of the Earth's way).
    double lon_v = 0, lat_v = 0, lon_s = 0, lat_s = 0;
    ecliptic(v, lon_v, lat_v);
    ecliptic(sun_direction_eci(jd), lon_s, lat_s);
    EXPECT_NEAR(wrap180(lon_v - (lon_s - 90.0)), 0.0, 0.97) << d;
    EXPECT_NEAR(lat_v, 0.0, 1e-9);
    // Maximum annual aberration (star 90° from the apex).
    const Eigen::Vector3d star = v.cross(Eigen::Vector3d(0, 0, 1)).normalized();
    sum_kappa += angle_between(aberrate(star, v), star) * kRadToArcsec;
    ++n;
  }
  // Annual mean of the maximum displacement ≈ constant of aberration 20.4955″.
  EXPECT_NEAR(sum_kappa / n, 20.4955, 0.02);
}

TEST(Aberration, OrbitalVelocityAddsAboutFiveArcsec) {
  // A 505 km satellite moves at 7.61 km/s: up to 5.24″ more, on top of the annual term.
  const double jd = julian_date_from_utc({2024, 3, 20, 6, 0, 0});
  const Eigen::Vector3d v_sat(0, 0, 7.6127);
  const Eigen::Vector3d star(1, 0, 0);
  EXPECT_NEAR(angle_between(aberrate(star, v_sat), star) * kRadToArcsec, 5.2375, 1e-3);
  const Eigen::Vector3d v_obs = observer_velocity_km_s(jd, v_sat);
  EXPECT_LT((v_obs - earth_velocity_km_s(jd) - v_sat).norm(), 1e-15);
}

}  // namespace
}  // namespace startrail
