#include "startrail/simulate/aberration.h"

#include <cmath>

#include <fmt/format.h>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"

namespace startrail {
namespace {

void check_inputs(const char* fn, const Eigen::Vector3d& p, const Eigen::Vector3d& v) {
  if (!p.allFinite() || p.norm() == 0) {
    throw Error(fmt::format("{}: star direction ({}, {}, {}) must be finite and non-zero", fn,
                            p.x(), p.y(), p.z()));
  }
  if (!v.allFinite() || v.norm() >= kSpeedOfLightKmS) {
    throw Error(fmt::format("{}: observer velocity ({}, {}, {}) km/s must be finite and below c",
                            fn, v.x(), v.y(), v.z()));
  }
}

// Low-precision solar coordinates (Astronomical Almanac, "Low precision formulas for the
// Sun", valid 1950–2050, ≈0.01°): with n = JD − 2451545.0,
//   L = 280.460° + 0.9856474° n   (mean longitude, aberration included)
//   g = 357.528° + 0.9856003° n   (mean anomaly)
//   λ = L + 1.915° sin g + 0.020° sin 2g       (ecliptic longitude of date)
//   R = 1.00014 − 0.01671 cos g − 0.00014 cos 2g  (AU)
// λ is referred to the J2000 ecliptic/equinox by subtracting the general precession in
// longitude, p = 5028.796″ per Julian century (ecliptic latitude change < 1″ is ignored).
struct SolarEcliptic {
  double lambda_rad, lambda_dot_rad_per_day, r_au, r_dot_au_per_day;
};

SolarEcliptic solar_ecliptic_j2000(double jd) {
  const double n = jd - kJ2000JulianDate;
  const double L = 280.460 + 0.9856474 * n;
  const double g_deg = 357.528 + 0.9856003 * n;
  const double g = std::fmod(g_deg, 360.0) * kDegToRad;
  const double gdot = 0.9856003 * kDegToRad;  // rad/day
  const double precession_deg_per_day = 5028.796 / 3600.0 / 36525.0;
  double lambda_deg = std::fmod(L, 360.0) + 1.915 * std::sin(g) + 0.020 * std::sin(2 * g) -
                      precession_deg_per_day * n;
  SolarEcliptic s;
  s.lambda_rad = lambda_deg * kDegToRad;
  s.lambda_dot_rad_per_day = (0.9856474 - precession_deg_per_day) * kDegToRad +
                             (1.915 * std::cos(g) + 0.040 * std::cos(2 * g)) * kDegToRad * gdot;
  s.r_au = 1.00014 - 0.01671 * std::cos(g) - 0.00014 * std::cos(2 * g);
  s.r_dot_au_per_day = (0.01671 * std::sin(g) + 0.00028 * std::sin(2 * g)) * gdot;
  return s;
}

Eigen::Vector3d ecliptic_to_equatorial_j2000(const Eigen::Vector3d& v) {
  const double eps = kObliquityJ2000Deg * kDegToRad;
  const double c = std::cos(eps), s = std::sin(eps);
  return {v.x(), c * v.y() - s * v.z(), s * v.y() + c * v.z()};
}

void check_jd(const char* fn, double jd) {
  if (!std::isfinite(jd)) throw Error(fmt::format("{}: Julian date {} is not finite", fn, jd));
}

}  // namespace

Eigen::Vector3d aberrate(const Eigen::Vector3d& star_unit,
                         const Eigen::Vector3d& observer_velocity_km_s) {
  check_inputs("aberrate", star_unit, observer_velocity_km_s);
  const Eigen::Vector3d p = star_unit.normalized();
  const Eigen::Vector3d V = observer_velocity_km_s / kSpeedOfLightKmS;
  const double inv_gamma = std::sqrt(1.0 - V.squaredNorm());
  const double pv = p.dot(V);
  Eigen::Vector3d out = (inv_gamma * p + (1.0 + pv / (1.0 + inv_gamma)) * V) / (1.0 + pv);
  return out.normalized();
}

Eigen::Vector3d aberrate_first_order(const Eigen::Vector3d& star_unit,
                                     const Eigen::Vector3d& observer_velocity_km_s) {
  check_inputs("aberrate_first_order", star_unit, observer_velocity_km_s);
  const Eigen::Vector3d p = star_unit.normalized();
  const Eigen::Vector3d V = observer_velocity_km_s / kSpeedOfLightKmS;
  return (p + V - p.dot(V) * p).normalized();
}

Eigen::Vector3d sun_direction_eci(double jd) {
  check_jd("sun_direction_eci", jd);
  SolarEcliptic s = solar_ecliptic_j2000(jd);
  return ecliptic_to_equatorial_j2000({std::cos(s.lambda_rad), std::sin(s.lambda_rad), 0.0});
}

double sun_distance_au(double jd) {
  check_jd("sun_distance_au", jd);
  return solar_ecliptic_j2000(jd).r_au;
}

double sun_right_ascension_deg(double jd) {
  double ra = 0, dec = 0;
  unit_to_radec(sun_direction_eci(jd), ra, dec);
  return ra;
}

Eigen::Vector3d earth_velocity_km_s(double jd) {
  check_jd("earth_velocity_km_s", jd);
  // Earth heliocentric position = −(geocentric Sun) = −R (cos λ, sin λ, 0) in the ecliptic.
  SolarEcliptic s = solar_ecliptic_j2000(jd);
  const double c = std::cos(s.lambda_rad), sn = std::sin(s.lambda_rad);
  Eigen::Vector3d v_ecl(-(s.r_dot_au_per_day * c - s.r_au * sn * s.lambda_dot_rad_per_day),
                        -(s.r_dot_au_per_day * sn + s.r_au * c * s.lambda_dot_rad_per_day), 0.0);
  return ecliptic_to_equatorial_j2000(v_ecl) * (kAstronomicalUnitKm / kSecondsPerDay);
}

}  // namespace startrail
