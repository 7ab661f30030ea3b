#include "startrail/simulate/orbit.h"

#include <cmath>
#include <string>

#include <fmt/format.h>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/simulate/aberration.h"

namespace startrail {
namespace {

constexpr double kTwoPi = 2.0 * kPi;

void require(bool ok, const char* field, double value, const char* expected) {
  if (!ok) {
    throw Error(fmt::format("KeplerianElements.{} = {}: expected {}", field, value, expected));
  }
}

// Angle reduced to [−π, π).
double wrap_pi(double a) {
  double w = std::fmod(a + kPi, kTwoPi);
  if (w < 0) w += kTwoPi;
  return w - kPi;
}

Eigen::Matrix3d rot_z(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}
Eigen::Matrix3d rot_x(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

}  // namespace

void KeplerianElements::validate() const {
  require(std::isfinite(semi_major_axis_km), "semi_major_axis_km", semi_major_axis_km,
          "a finite value in km");
  require(semi_major_axis_km > 0, "semi_major_axis_km", semi_major_axis_km, "> 0 km");
  require(std::isfinite(eccentricity), "eccentricity", eccentricity, "a finite value");
  require(eccentricity >= 0 && eccentricity < 1, "eccentricity", eccentricity,
          "0 <= e < 1 (closed orbit)");
  require(std::isfinite(inclination_deg) && inclination_deg >= 0 && inclination_deg <= 180,
          "inclination_deg", inclination_deg, "a value in [0, 180] degrees");
  require(std::isfinite(raan_deg), "raan_deg", raan_deg, "a finite angle in degrees");
  require(std::isfinite(arg_perigee_deg), "arg_perigee_deg", arg_perigee_deg,
          "a finite angle in degrees");
  require(std::isfinite(mean_anomaly_deg), "mean_anomaly_deg", mean_anomaly_deg,
          "a finite angle in degrees");
  require(std::isfinite(epoch_jd) && epoch_jd > 0, "epoch_jd", epoch_jd,
          "a finite, positive Julian date");
  double rp = perigee_radius_km();
  if (!(rp >= kEarthRadiusKm + kMinPerigeeAltitudeKm)) {
    throw Error(fmt::format(
        "KeplerianElements: perigee radius a(1-e) = {:.3f} km (a = {} km, e = {}): expected "
        ">= {:.3f} km (Earth radius {} km + {} km)",
        rp, semi_major_axis_km, eccentricity, kEarthRadiusKm + kMinPerigeeAltitudeKm,
        kEarthRadiusKm, kMinPerigeeAltitudeKm));
  }
}

double solve_kepler_equation(double mean_anomaly_rad, double e) {
  if (!std::isfinite(mean_anomaly_rad) || !std::isfinite(e) || e < 0 || e >= 1) {
    throw Error(fmt::format("solve_kepler_equation: M = {}, e = {}: expected finite M, 0 <= e < 1",
                            mean_anomaly_rad, e));
  }
  // Solve for M in [−π, π), where the root E lies in [M − e, M + e] ∩ [−π, π] and
  // f(E) = E − e sin E − M is increasing (f' = 1 − e cos E >= 1 − e > 0).
  double m = wrap_pi(mean_anomaly_rad);
  double turns = mean_anomaly_rad - m;  // multiple of 2π
  double lo = std::max(-kPi, m - e), hi = std::min(kPi, m + e);
  // Starting guess: good for small e; for high e near perigee a cube-root-like start is
  // handled by the bracketing fallback.
  double E = m + e * std::sin(m) / (1.0 - std::sin(m + e) + std::sin(m));
  if (!(E >= lo && E <= hi)) E = 0.5 * (lo + hi);
  bool converged = false;
  for (int iter = 0; iter < 200; ++iter) {
    const double f = E - e * std::sin(E) - m;
    if (f == 0) break;
    (f > 0 ? hi : lo) = E;
    double next = E - f / (1.0 - e * std::cos(E));
    if (!(next >= lo && next <= hi)) next = 0.5 * (lo + hi);  // Newton left the bracket: bisect
    const double change = std::abs(next - E);
    E = next;
    if (converged) break;  // one more Newton step after the step size became negligible
    if (change <= 1e-14 * std::max(1.0, std::abs(E))) converged = true;
  }
  return E + turns;
}

KeplerOrbit::KeplerOrbit(const KeplerianElements& e, const KeplerOrbitOptions& o)
    : elements_(e), options_(o) {
  elements_.validate();
  double a = e.semi_major_axis_km;
  n_ = std::sqrt(kEarthMuKm3S2 / (a * a * a));
  mean_anomaly_rate_ = n_;
  if (o.j2_secular) {
    // Secular first-order J2 rates of the mean elements (e.g. Vallado, Fundamentals of
    // Astrodynamics, §9.6):  k = 1.5 n J2 (R/p)²
    //   dΩ/dt = −k cos i,  dω/dt = k (2 − 2.5 sin² i),  dM/dt = n + k √(1−e²) (1 − 1.5 sin² i).
    double p = a * (1.0 - e.eccentricity * e.eccentricity);
    double k = 1.5 * n_ * kEarthJ2 * (kEarthRadiusKm / p) * (kEarthRadiusKm / p);
    double inc = e.inclination_deg * kDegToRad;
    double s2 = std::sin(inc) * std::sin(inc);
    raan_rate_ = -k * std::cos(inc);
    argp_rate_ = k * (2.0 - 2.5 * s2);
    mean_anomaly_rate_ =
        n_ + k * std::sqrt(1.0 - e.eccentricity * e.eccentricity) * (1.0 - 1.5 * s2);
  }
}

double KeplerOrbit::period_s() const { return kTwoPi / n_; }
double KeplerOrbit::mean_motion_rad_s() const { return n_; }

double KeplerOrbit::seconds_since_epoch(double jd) const {
  return (jd - elements_.epoch_jd) * kSecondsPerDay;
}

OrbitState KeplerOrbit::state_at(double jd) const {
  return state_at_seconds_since_epoch(seconds_since_epoch(jd));
}

OrbitState KeplerOrbit::state_at_seconds_since_epoch(double dt_s) const {
  return sample_at_seconds_since_epoch(dt_s).state;
}

OrbitSample KeplerOrbit::sample_at_seconds_since_epoch(double dt_s) const {
  if (!std::isfinite(dt_s)) {
    throw Error(fmt::format("KeplerOrbit: time offset {} s is not finite", dt_s));
  }
  const KeplerianElements& el = elements_;
  const double e = el.eccentricity, a = el.semi_major_axis_km;
  // Mean anomaly; the drift is reduced modulo 2π first so large offsets keep precision.
  double m =
      wrap_pi(el.mean_anomaly_deg * kDegToRad) + std::fmod(mean_anomaly_rate_ * dt_s, kTwoPi);
  double E = solve_kepler_equation(m, e);
  double cosE = std::cos(E), sinE = std::sin(E);
  double one_minus = 1.0 - e * cosE;
  double sq = std::sqrt(1.0 - e * e);
  double nu = 2.0 * std::atan2(std::sqrt(1.0 + e) * std::sin(0.5 * E),
                               std::sqrt(1.0 - e) * std::cos(0.5 * E));
  double r = a * one_minus;
  double raan = el.raan_deg * kDegToRad + raan_rate_ * dt_s;
  double argp = el.arg_perigee_deg * kDegToRad + argp_rate_ * dt_s;
  double u = argp + nu;
  double inc = el.inclination_deg * kDegToRad;

  // Rates: dE/dt = Ṁ / (1 − e cos E);  dν/dE = √(1−e²) / (1 − e cos E).
  double Edot = mean_anomaly_rate_ / one_minus;
  double nudot = Edot * sq / one_minus;
  double rdot = a * e * sinE * Edot;
  double udot = argp_rate_ + nudot;

  OrbitSample s;
  s.rsw_to_inertial = rot_z(raan) * rot_x(inc) * rot_z(u);
  Eigen::Vector3d rhat = s.rsw_to_inertial.col(0);
  Eigen::Vector3d shat = s.rsw_to_inertial.col(1);
  Eigen::Vector3d hhat = s.rsw_to_inertial.col(2);
  s.rsw_rate_inertial = raan_rate_ * Eigen::Vector3d::UnitZ() + udot * hhat;
  s.state.position_km = r * rhat;
  s.state.velocity_km_s =
      rdot * rhat + r * udot * shat + raan_rate_ * Eigen::Vector3d::UnitZ().cross(r * rhat);
  s.radius_km = r;
  s.eccentric_anomaly_rad = E;
  s.true_anomaly_rad = nu;
  s.argument_of_latitude_rad = u;
  s.raan_rad = raan;
  return s;
}

KeplerianElements zy3_like_orbit(double epoch_jd) {
  KeplerianElements el;
  el.epoch_jd = epoch_jd;
  el.semi_major_axis_km = kEarthRadiusKm + 500.0;
  el.eccentricity = 0.001;
  el.inclination_deg = 97.4;
  el.arg_perigee_deg = 90.0;
  el.mean_anomaly_deg = 0.0;
  // Local time at the ascending node 22:30 → Ω − α_sun = (22.5 − 12) h × 15°/h = 157.5°;
  // the descending node (Ω + 180°) is then at 10:30.
  double raan = std::fmod(sun_right_ascension_deg(epoch_jd) + 157.5, 360.0);
  el.raan_deg = raan < 0 ? raan + 360.0 : raan;
  el.validate();
  return el;
}

double local_solar_time_hours(const Eigen::Vector3d& position_eci, double jd) {
  double ra = 0, dec = 0;
  unit_to_radec(position_eci, ra, dec);
  double h = 12.0 + (ra - sun_right_ascension_deg(jd)) / 15.0;
  h = std::fmod(h, 24.0);
  return h < 0 ? h + 24.0 : h;
}

}  // namespace startrail
