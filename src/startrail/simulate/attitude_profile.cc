#include "startrail/simulate/attitude_profile.h"

#include <cmath>

#include <fmt/format.h>

#include "startrail/core/error.h"
#include "startrail/core/random.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"
#include "startrail/simulate/aberration.h"

namespace startrail {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Right Jacobian of SO(3): for the frame turned by exp([θ×]) (active), the angular velocity in
// the turned frame's components is J_r(θ) θ̇.
Eigen::Matrix3d right_jacobian(const Eigen::Vector3d& theta) {
  const double t2 = theta.squaredNorm();
  double a, b;  // (1 − cos t)/t², (t − sin t)/t³
  if (t2 < 1e-8) {
    a = 0.5 - t2 / 24.0 + t2 * t2 / 720.0;
    b = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0;
  } else {
    const double t = std::sqrt(t2);
    a = (1.0 - std::cos(t)) / t2;
    b = (t - std::sin(t)) / (t2 * t);
  }
  const Eigen::Matrix3d k = skew(theta);
  return Eigen::Matrix3d::Identity() - a * k + b * k * k;
}

double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;  // exact, library-independent
}

void check_quaternion(const char* field, const Eigen::Quaterniond& q) {
  if (!q.coeffs().allFinite() || std::abs(q.norm() - 1.0) > 1e-6) {
    throw Error(fmt::format(
        "AttitudeProfileOptions.{} = ({}, {}, {}, {}): expected a finite unit quaternion "
        "(|q| within 1e-6 of 1), got |q| = {}",
        field, q.w(), q.x(), q.y(), q.z(), q.norm()));
  }
}

}  // namespace

Eigen::Quaterniond star_sensor_mounting(double zenith_tilt_deg, double azimuth_deg) {
  if (!std::isfinite(zenith_tilt_deg) || !std::isfinite(azimuth_deg)) {
    throw Error(fmt::format("star_sensor_mounting: tilt {} / azimuth {} deg must be finite",
                            zenith_tilt_deg, azimuth_deg));
  }
  // Zenith-looking frame: sensor x = body x, sensor z = −body z, sensor y = z × x = −body y.
  Eigen::Matrix3d axes0;  // columns: sensor axes in body components
  axes0.col(0) = Eigen::Vector3d::UnitX();
  axes0.col(1) = -Eigen::Vector3d::UnitY();
  axes0.col(2) = -Eigen::Vector3d::UnitZ();
  const double az = azimuth_deg * kDegToRad;
  const Eigen::Vector3d d(std::cos(az), std::sin(az), 0.0);
  const Eigen::Vector3d axis = (-Eigen::Vector3d::UnitZ()).cross(d).normalized();
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(zenith_tilt_deg * kDegToRad, axis).toRotationMatrix();
  const Eigen::Matrix3d sensor_in_body = tilt * axes0;
  // body→sensor components: rows are the sensor axes in body components.
  Eigen::Quaterniond q(Eigen::Matrix3d(sensor_in_body.transpose()));
  q.normalize();
  return q;
}

void AttitudeProfileOptions::validate() const {
  check_quaternion("inertial_attitude", inertial_attitude);
  check_quaternion("body_to_sensor", body_to_sensor);
  if (!slew_rate_body.allFinite()) {
    throw Error(
        fmt::format("AttitudeProfileOptions.slew_rate_body = ({}, {}, {}): expected "
                    "finite rad/s",
                    slew_rate_body.x(), slew_rate_body.y(), slew_rate_body.z()));
  }
  if (!std::isfinite(jitter_rad) || jitter_rad < 0) {
    throw Error(
        fmt::format("AttitudeProfileOptions.jitter_rad = {}: expected a finite RMS angle >= 0 rad",
                    jitter_rad));
  }
  if (!std::isfinite(jitter_frequency_hz) || jitter_frequency_hz <= 0) {
    throw Error(fmt::format(
        "AttitudeProfileOptions.jitter_frequency_hz = {}: expected a finite frequency > 0 Hz",
        jitter_frequency_hz));
  }
  if (pointing != Pointing::kEarthPointing && pointing != Pointing::kInertial) {
    throw Error("AttitudeProfileOptions.pointing: unknown pointing mode");
  }
}

AttitudeProfile::AttitudeProfile(const AttitudeProfileOptions& o, const KeplerOrbit& orbit,
                                 double start_jd)
    : options_(o), orbit_(orbit), start_jd_(start_jd) {
  options_.validate();
  if (!std::isfinite(start_jd)) {
    throw Error(fmt::format("AttitudeProfile: start_jd = {} is not finite", start_jd));
  }
  options_.inertial_attitude.normalize();
  options_.body_to_sensor.normalize();
  start_offset_s_ = orbit_.seconds_since_epoch(start_jd);
  const double amplitude = options_.jitter_rad * std::sqrt(2.0 / kJitterTones);
  for (int axis = 0; axis < 3; ++axis) {
    std::mt19937_64 rng = make_rng(options_.seed, static_cast<std::uint64_t>(axis));
    for (int k = 0; k < kJitterTones; ++k) {
      const double multiplier = 0.5 + uniform01(rng);
      const double phase = 2.0 * kPi * uniform01(rng);
      tones_[axis][k] = {amplitude, 2.0 * kPi * options_.jitter_frequency_hz * multiplier, phase};
    }
  }
}

void AttitudeProfile::jitter(double t_s, Eigen::Vector3d& theta, Eigen::Vector3d& theta_dot) const {
  theta.setZero();
  theta_dot.setZero();
  if (options_.jitter_rad == 0) return;
  for (int axis = 0; axis < 3; ++axis) {
    for (const Tone& tone : tones_[axis]) {
      const double arg = tone.angular_frequency_rad_s * t_s + tone.phase_rad;
      theta[axis] += tone.amplitude_rad * std::sin(arg);
      theta_dot[axis] += tone.amplitude_rad * tone.angular_frequency_rad_s * std::cos(arg);
    }
  }
}

Eigen::Vector3d AttitudeProfile::jitter_angle(double t_s) const {
  Eigen::Vector3d theta, theta_dot;
  jitter(t_s, theta, theta_dot);
  return theta;
}

void AttitudeProfile::body_attitude_and_rate(double t_s, Eigen::Quaterniond& q,
                                             Eigen::Vector3d& w) const {
  if (!std::isfinite(t_s)) throw Error(fmt::format("AttitudeProfile: t = {} s is not finite", t_s));
  // Base attitude B (inertial → base body) and its rate in base-body components.
  Eigen::Quaterniond q_base = options_.inertial_attitude;
  Eigen::Vector3d w_base = Eigen::Vector3d::Zero();
  if (options_.pointing == AttitudeProfileOptions::Pointing::kEarthPointing) {
    const OrbitSample s = orbit_.sample_at_seconds_since_epoch(start_offset_s_ + t_s);
    Eigen::Matrix3d c;                                 // rows: LVLH body axes in ECI components
    c.row(0) = s.rsw_to_inertial.col(1).transpose();   // x_b = ŝ (along-track)
    c.row(1) = -s.rsw_to_inertial.col(2).transpose();  // y_b = −ĥ
    c.row(2) = -s.rsw_to_inertial.col(0).transpose();  // z_b = −r̂ (nadir)
    q_base = Eigen::Quaterniond(c);
    w_base = c * s.rsw_rate_inertial;
  }
  // Slew S: body turned by +slew·t relative to the base.
  const Eigen::Quaterniond q_slew = quaternion_from_rotation_vector(-options_.slew_rate_body * t_s);
  const Eigen::Vector3d w_slewed = options_.slew_rate_body + q_slew * w_base;
  // Jitter J: body turned by +θ(t) relative to the slewed frame.
  Eigen::Vector3d theta, theta_dot;
  jitter(t_s, theta, theta_dot);
  const Eigen::Quaterniond q_jit = quaternion_from_rotation_vector(-theta);
  w = right_jacobian(theta) * theta_dot + q_jit * w_slewed;
  q = (q_jit * q_slew * q_base).normalized();
}

Eigen::Quaterniond AttitudeProfile::body_attitude(double t_s) const {
  Eigen::Quaterniond q;
  Eigen::Vector3d w;
  body_attitude_and_rate(t_s, q, w);
  return q;
}

Eigen::Vector3d AttitudeProfile::angular_velocity_body(double t_s) const {
  Eigen::Quaterniond q;
  Eigen::Vector3d w;
  body_attitude_and_rate(t_s, q, w);
  return w;
}

Eigen::Quaterniond AttitudeProfile::sensor_attitude(double t_s) const {
  Eigen::Quaterniond q = (options_.body_to_sensor * body_attitude(t_s)).normalized();
  if (q.w() < 0) q.coeffs() *= -1;
  return q;
}

Eigen::Vector3d AttitudeProfile::angular_velocity_sensor(double t_s) const {
  return options_.body_to_sensor * angular_velocity_body(t_s);
}

double AttitudeProfile::angular_rate_deg_s(double t_s) const {
  return angular_velocity_body(t_s).norm() * kRadToDeg;
}

Eigen::Vector3d AttitudeProfile::boresight_inertial(double t_s) const {
  return sensor_attitude(t_s).conjugate() * Eigen::Vector3d::UnitZ();
}

double AttitudeProfile::earth_limb_margin_deg(double t_s) const {
  const Eigen::Vector3d r = orbit_state(t_s).position_km;
  const double earth_radius = std::asin(std::min(1.0, kEarthRadiusKm / r.norm()));
  return (angle_between(boresight_inertial(t_s), -r) - earth_radius) * kRadToDeg;
}

double AttitudeProfile::sun_angle_deg(double t_s) const {
  return angle_between(boresight_inertial(t_s), sun_direction_eci(julian_date(t_s))) * kRadToDeg;
}

OrbitState AttitudeProfile::orbit_state(double t_s) const {
  return orbit_.state_at_seconds_since_epoch(start_offset_s_ + t_s);
}

double AttitudeProfile::julian_date(double t_s) const { return start_jd_ + t_s / kSecondsPerDay; }

}  // namespace startrail
