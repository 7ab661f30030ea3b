#pragma once
// Satellite orbit: Keplerian two-body motion (optionally with the secular J2 drift of the
// node, perigee and mean anomaly), states in the Earth-centred inertial frame with J2000 axes.
//
// Units: km, km/s, seconds, degrees in the element set (radians only where a name says _rad).
// Times: UTC Julian dates (geometry/time.h). For precise differencing use the
// *_since_epoch functions, which take seconds since the element epoch and so avoid the
// ~40 µs rounding of a Julian date stored in a double.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "startrail/geometry/time.h"

namespace startrail {

constexpr double kEarthMuKm3S2 = 398600.4418;    // GM of the Earth, km³/s² (WGS 84 / EGM96)
constexpr double kEarthRadiusKm = 6378.137;      // equatorial radius, km (WGS 84)
constexpr double kEarthJ2 = 1.08262668e-3;       // second zonal harmonic (EGM96, unnormalised)
constexpr double kMinPerigeeAltitudeKm = 100.0;  // validate(): perigee must be above this

// Classical orbital elements at an epoch. The defaults describe a ZY-3-like sun-synchronous
// orbit (ZY-3 nominal altitude ~505 km): a = 6878.137 km, i.e. 500 km above the equatorial
// radius (≈507 km above the mean radius 6371 km), so with e = 0.001 perigee/apogee altitudes
// are 493.1 / 506.9 km; inclination 97.4° (sun-synchronous with J2 at this height: the node
// drifts 0.985°/day). RAAN 0 and epoch J2000 are placeholders: use zy3_like_orbit(epoch_jd)
// to get the node that gives a 10:30 descending-node local time.
struct KeplerianElements {
  double semi_major_axis_km = 6878.137;  // a, km
  double eccentricity = 0.001;           // e, 0 <= e < 1
  double inclination_deg = 97.4;         // i, [0, 180]
  double raan_deg = 0.0;                 // Ω, right ascension of the ascending node
  double arg_perigee_deg = 90.0;         // ω, argument of perigee
  double mean_anomaly_deg = 0.0;         // M at the epoch (0 → satellite at perigee)
  double epoch_jd = kJ2000JulianDate;    // UTC Julian date of the elements

  // Throws Error naming the field when: a value is not finite; a <= 0; e < 0 or e >= 1;
  // i outside [0, 180]; perigee radius a(1−e) < kEarthRadiusKm + kMinPerigeeAltitudeKm;
  // epoch_jd <= 0.
  void validate() const;
  double perigee_radius_km() const { return semi_major_axis_km * (1.0 - eccentricity); }
  double apogee_radius_km() const { return semi_major_axis_km * (1.0 + eccentricity); }
};

struct OrbitState {
  Eigen::Vector3d position_km = Eigen::Vector3d::Zero();    // ECI, J2000 axes
  Eigen::Vector3d velocity_km_s = Eigen::Vector3d::Zero();  // exact d(position)/dt of the model
};

struct KeplerOrbitOptions {
  // Add the secular J2 rates of Ω, ω and M (mean elements; no short-period terms). Off by
  // default: over a few minutes of imaging the effect is a few metres.
  bool j2_secular = false;
};

// Everything about the orbit at one instant, for frame construction.
struct OrbitSample {
  OrbitState state;
  double radius_km = 0;
  double eccentric_anomaly_rad = 0;
  double true_anomaly_rad = 0;
  double argument_of_latitude_rad = 0;  // u = ω + ν
  double raan_rad = 0;                  // Ω at this instant (drifts with J2)
  // Columns: radial r̂, along-track ŝ = ĥ × r̂, orbit normal ĥ (= r × v / |r × v| for two-body),
  // in ECI components.
  Eigen::Matrix3d rsw_to_inertial = Eigen::Matrix3d::Identity();
  // Angular velocity of the RSW frame w.r.t. inertial, ECI components, rad/s
  // (= h / r² along ĥ for two-body, plus dΩ/dt about the pole with J2).
  Eigen::Vector3d rsw_rate_inertial = Eigen::Vector3d::Zero();
};

// Eccentric anomaly E (radians) solving Kepler's equation E − e sin E = M, for 0 <= e < 1
// and any M (radians). Safeguarded Newton; |residual| <= ~1e-15. Returns E with the same
// 2π-turn count as M.
double solve_kepler_equation(double mean_anomaly_rad, double eccentricity);

class KeplerOrbit {
 public:
  explicit KeplerOrbit(const KeplerianElements& e, const KeplerOrbitOptions& o = {});  // validates

  OrbitState state_at(double jd) const;
  OrbitState state_at_seconds_since_epoch(double dt_s) const;
  OrbitSample sample_at_seconds_since_epoch(double dt_s) const;
  // Seconds from the element epoch to `jd`.
  double seconds_since_epoch(double jd) const;

  double period_s() const;           // 2π / n, n = √(μ/a³) (anomalistic, two-body)
  double mean_motion_rad_s() const;  // n, two-body
  // Secular rates actually used (zero unless options.j2_secular), rad/s.
  double raan_rate_rad_s() const { return raan_rate_; }
  double arg_perigee_rate_rad_s() const { return argp_rate_; }
  double mean_anomaly_rate_rad_s() const { return mean_anomaly_rate_; }  // includes n
  const KeplerianElements& elements() const { return elements_; }
  const KeplerOrbitOptions& options() const { return options_; }

 private:
  KeplerianElements elements_;
  KeplerOrbitOptions options_;
  double n_ = 0, raan_rate_ = 0, argp_rate_ = 0, mean_anomaly_rate_ = 0;
};

// A sun-synchronous ZY-3-like orbit: a = 6878.137 km (500 km above the equator), e = 0.001,
// i = 97.4°, ω = 90°, M = 0 at the epoch, and the RAAN set so the local (apparent) solar time at
// the descending node is 10:30: Ω = α_sun(epoch) + 157.5° (LTAN 22:30), with α_sun the
// apparent right ascension of the Sun (sun_direction_eci, aberration.h) in J2000 axes.
KeplerianElements zy3_like_orbit(double epoch_jd);

// Local apparent solar time (hours, [0, 24)) of a point with ECI position `r` at `jd`:
// 12 h + (α_point − α_sun) / 15°.
double local_solar_time_hours(const Eigen::Vector3d& position_eci, double jd);

}  // namespace startrail
