#pragma once
// Time-varying attitude of a star sensor on a satellite: a base attitude (Earth-pointing or
// inertial), a constant slew, small seeded jitter, and a fixed body→sensor mounting.
//
// Conventions (geometry/rotation.h): quaternions are Hamilton, scalar first, and map
// components FROM the first-named frame TO the second (v_sensor = q * v_inertial).
// Angular velocities are PHYSICAL rates of a frame relative to inertial (right-hand rule),
// so for q = inertial→frame:  dq/dt = −½ (0, ω_frame) ⊗ q,  ω in that frame's components.
//
// Composition, inertial → sensor:
//   q_sensor(t) = body_to_sensor ⊗ J(t) ⊗ S(t) ⊗ B(t)
//   B(t) base attitude (inertial→base body frame):
//        kEarthPointing: the LVLH frame of the orbit —  z_b = −r̂ (nadir),
//          y_b = −ĥ (minus the orbit normal, ĥ ∥ r × v), x_b = y_b × z_b = ĥ × r̂ (along-track,
//          = velocity direction for a circular orbit). Rotates at −(h/r²) about y_b.
//        kInertial: options.inertial_attitude (constant).
//   S(t) slew (base→slewed): the body physically turns by the rotation vector
//        slew_rate_body·t (body axes) relative to the base, i.e.
//        S(t) = quaternion_from_rotation_vector(−slew_rate_body·t); adds +slew_rate_body to ω.
//   J(t) jitter (slewed→body): the body physically turns by the small rotation vector θ(t)
//        (body axes), J = quaternion_from_rotation_vector(−θ(t)). Each component of θ is a sum of
//        kJitterTones sinusoids  A sin(2π f_k t + φ_k), with A = jitter_rad·√(2/kJitterTones) so
//        that the RMS (1-σ over time and phases) of each axis is jitter_rad. Frequencies are
//        f_k = jitter_frequency_hz·m_k, m_k uniform in [0.5, 1.5], and phases φ_k uniform in
//        [0, 2π), all drawn from make_rng(seed, axis). The jitter rate uses the exact SO(3)
//        Jacobian, so angular_velocity_sensor() is the exact derivative of sensor_attitude().
//   body_to_sensor: fixed mounting (v_sensor = body_to_sensor * v_body).
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "startrail/simulate/orbit.h"

namespace startrail {

// Default mounting: boresight (sensor +z) tilted kDefaultSensorZenithTiltDeg from the zenith
// (body −z) towards body +y (−orbit normal; for the 10:30 LTDN orbit the Sun is on the +ĥ
// side, so this tilts away from the Sun), sensor +x = body +x (along-track). The boresight is
// then 180 − 68 − 45 = 67° above the Earth's limb at 505 km.
constexpr double kDefaultSensorZenithTiltDeg = 45.0;

// Mounting (body→sensor) whose boresight is tilted `zenith_tilt_deg` from the zenith (body −z)
// towards the body-frame azimuth `azimuth_deg` (0 = +x along-track, 90 = +y). Built by rotating
// the zenith-looking frame (sensor x = body x, z = −body z) about (−z_b) × d by the tilt.
Eigen::Quaterniond star_sensor_mounting(double zenith_tilt_deg, double azimuth_deg = 90.0);
inline Eigen::Quaterniond default_body_to_sensor() {
  return star_sensor_mounting(kDefaultSensorZenithTiltDeg, 90.0);
}

struct AttitudeProfileOptions {
  enum class Pointing { kEarthPointing, kInertial };
  Pointing pointing = Pointing::kEarthPointing;
  // Inertial mode: body attitude (inertial→body) held constant (apart from slew/jitter).
  Eigen::Quaterniond inertial_attitude = Eigen::Quaterniond::Identity();
  // Constant slew rate on top of the base attitude, body axes, rad/s (see header comment).
  Eigen::Vector3d slew_rate_body = Eigen::Vector3d::Zero();
  // Jitter: RMS angle per body axis (rad, >= 0; 0 = off), nominal frequency (Hz, > 0), seed.
  double jitter_rad = 0;
  double jitter_frequency_hz = 1.0;
  std::uint64_t seed = 1;
  // Mounting: body→sensor rotation (v_sensor = body_to_sensor * v_body).
  Eigen::Quaterniond body_to_sensor = default_body_to_sensor();

  // Throws Error for non-finite values, jitter_rad < 0, jitter_frequency_hz <= 0, or a
  // quaternion whose norm is not within 1e-6 of 1.
  void validate() const;
};

class AttitudeProfile {
 public:
  static constexpr int kJitterTones = 3;

  // Copies the orbit; validates the options.
  AttitudeProfile(const AttitudeProfileOptions& o, const KeplerOrbit& orbit, double start_jd);

  // t_s: seconds since start_jd. Inertial → sensor (Hamilton, scalar-first; v_sensor = q * v_i),
  // normalised, sign chosen with q0 >= 0 (as attitude_from_pointing).
  Eigen::Quaterniond sensor_attitude(double t_s) const;
  // Inertial → body (before the mounting).
  Eigen::Quaterniond body_attitude(double t_s) const;
  // Angular velocity of the sensor frame w.r.t. inertial, in SENSOR components, rad/s.
  Eigen::Vector3d angular_velocity_sensor(double t_s) const;
  // Same, body frame and body components.
  Eigen::Vector3d angular_velocity_body(double t_s) const;
  // |angular velocity|, degrees per second.
  double angular_rate_deg_s(double t_s) const;
  // Boresight (sensor +z) in ECI components.
  Eigen::Vector3d boresight_inertial(double t_s) const;
  // Angle of the boresight above the Earth's limb, degrees: angle(boresight, nadir) minus the
  // Earth's angular radius asin(R_e / r) (spherical Earth, R_e = kEarthRadiusKm; no
  // atmosphere). Negative: the boresight hits the Earth.
  double earth_limb_margin_deg(double t_s) const;
  // Angle between the boresight and the Sun (sun_direction_eci), degrees.
  double sun_angle_deg(double t_s) const;
  // Satellite state (ECI) at t_s.
  OrbitState orbit_state(double t_s) const;
  // Julian date of t_s (start_jd + t_s / 86400).
  double julian_date(double t_s) const;
  // Jitter rotation vector θ(t) (body axes, rad; zero when jitter_rad == 0).
  Eigen::Vector3d jitter_angle(double t_s) const;

  const AttitudeProfileOptions& options() const { return options_; }
  const KeplerOrbit& orbit() const { return orbit_; }
  double start_jd() const { return start_jd_; }

 private:
  struct Tone {
    double amplitude_rad, angular_frequency_rad_s, phase_rad;
  };
  void body_attitude_and_rate(double t_s, Eigen::Quaterniond& q, Eigen::Vector3d& w) const;
  void jitter(double t_s, Eigen::Vector3d& theta, Eigen::Vector3d& theta_dot) const;

  AttitudeProfileOptions options_;
  KeplerOrbit orbit_;
  double start_jd_;
  double start_offset_s_;  // start_jd − epoch, seconds
  Tone tones_[3][kJitterTones];
};

}  // namespace startrail
