#pragma once
// Stellar aberration and the low-precision solar ephemeris it needs.
//
// Frame: ECI with J2000 (≈ ICRS) axes. The annual term uses the Earth's HELIOcentric velocity
// (the barycentric one differs by ≲ 13 m/s, i.e. ≲ 0.01″). The observer velocity for a satellite
// is earth_velocity_km_s(jd) + satellite ECI velocity (Galilean sum; the error is O(v²/c²)).
#include <Eigen/Core>

namespace startrail {

constexpr double kSpeedOfLightKmS = 299792.458;
constexpr double kAstronomicalUnitKm = 149597870.7;
constexpr double kObliquityJ2000Deg = 23.4392911;  // mean obliquity of the ecliptic at J2000

// Apparent direction (unit) of a star whose geometric (catalogue, at-rest) direction is
// `star_unit`, seen by an observer moving with `observer_velocity_km_s` (ECI). Exact special
// relativistic formula (as in SOFA iauAb without light deflection), with V = v/c, γ⁻¹ = √(1−V²):
//   p' = (γ⁻¹ p + (1 + p·V / (1 + γ⁻¹)) V) / (1 + p·V), then normalised.
// A star 90° from the apex is displaced by asin(|V|) towards the apex (20.5″ at 29.8 km/s);
// a star at the apex or antapex is not displaced. `star_unit` need not be normalised.
// Throws Error for a zero / non-finite direction or |v| >= c.
Eigen::Vector3d aberrate(const Eigen::Vector3d& star_unit,
                         const Eigen::Vector3d& observer_velocity_km_s);
// First-order (classical) formula p' = normalise(p + V − (p·V) p); differs from aberrate()
// by O(V²) ≈ 1e-8 rad at 30 km/s.
Eigen::Vector3d aberrate_first_order(const Eigen::Vector3d& star_unit,
                                     const Eigen::Vector3d& observer_velocity_km_s);

// Heliocentric velocity of the Earth, km/s, ECI J2000 axes, from the derivative of the
// Astronomical Almanac low-precision solar coordinates (≈0.01° in longitude, 1950–2050),
// accurate to ~0.02 km/s in magnitude and ~0.01° in direction.
Eigen::Vector3d earth_velocity_km_s(double jd);
// Geocentric unit vector of the Sun (J2000 axes) and its distance in AU, same ephemeris.
// Ecliptic longitude of date is reduced to J2000 by the general precession (5028.8″/century).
Eigen::Vector3d sun_direction_eci(double jd);
double sun_distance_au(double jd);
// Apparent right ascension of the Sun in J2000 axes, degrees in [0, 360).
double sun_right_ascension_deg(double jd);

// Observer velocity for aberration: Earth heliocentric + satellite ECI velocity, km/s.
inline Eigen::Vector3d observer_velocity_km_s(double jd, const Eigen::Vector3d& satellite_v) {
  return earth_velocity_km_s(jd) + satellite_v;
}

}  // namespace startrail
