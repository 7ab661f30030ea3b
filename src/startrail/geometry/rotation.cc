#include "startrail/geometry/rotation.h"

#include <cmath>

namespace startrail {

Eigen::Vector3d radec_to_unit(double ra_deg, double dec_deg) {
  double ra = ra_deg * kDegToRad, dec = dec_deg * kDegToRad;
  return {std::cos(dec) * std::cos(ra), std::cos(dec) * std::sin(ra), std::sin(dec)};
}

void unit_to_radec(const Eigen::Vector3d& v, double& ra_deg, double& dec_deg) {
  double ra = std::atan2(v.y(), v.x()) * kRadToDeg;
  if (ra < 0) ra += 360.0;
  if (ra >= 360.0) ra -= 360.0;
  ra_deg = ra;
  dec_deg = std::atan2(v.z(), std::hypot(v.x(), v.y())) * kRadToDeg;
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Eigen::Quaterniond attitude_from_pointing(double ra_deg, double dec_deg, double roll_deg) {
  Eigen::Vector3d z = radec_to_unit(ra_deg, dec_deg);
  // North direction projected onto the sky plane at the boresight.
  Eigen::Vector3d pole(0, 0, 1);
  Eigen::Vector3d north = pole - pole.dot(z) * z;
  if (north.norm() < 1e-9) north = Eigen::Vector3d(-1, 0, 0) - Eigen::Vector3d(-1, 0, 0).dot(z) * z;
  north.normalize();
  // Roll 0: image −y points north, so sensor +y = −north; x = y × z completes a right frame.
  Eigen::Vector3d y = -north;
  Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d R_sensor_to_inertial;
  R_sensor_to_inertial.col(0) = x;
  R_sensor_to_inertial.col(1) = y;
  R_sensor_to_inertial.col(2) = z;
  Eigen::Quaterniond q_s2i(R_sensor_to_inertial);
  Eigen::Quaterniond roll(Eigen::AngleAxisd(roll_deg * kDegToRad, Eigen::Vector3d::UnitZ()));
  // Rolling the sensor by +roll about its own z: v_sensor' = roll* ⊗ v_sensor.
  Eigen::Quaterniond q = (q_s2i * roll).conjugate();
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;
  return q;
}

Eigen::Vector3d boresight_inertial(const Eigen::Quaterniond& q) {
  return q.conjugate() * Eigen::Vector3d::UnitZ();
}

Eigen::Quaterniond quaternion_from_rotation_vector(const Eigen::Vector3d& rotvec) {
  double angle = rotvec.norm();
  if (angle < 1e-300) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotvec / angle));
}

Eigen::Vector3d rotation_vector_from_quaternion(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() *= -1;
  double s = q.vec().norm();
  if (s < 1e-300) return Eigen::Vector3d::Zero();
  double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() / s * angle;
}

AttitudeError attitude_error(const Eigen::Quaterniond& q_est, const Eigen::Quaterniond& q_true) {
  // Error rotation in the true sensor frame: v_est_sensor = dq * v_true_sensor.
  Eigen::Quaterniond dq = (q_est.normalized() * q_true.normalized().conjugate()).normalized();
  if (dq.w() < 0) dq.coeffs() *= -1;
  AttitudeError e;
  e.total_arcsec = 2.0 * std::atan2(dq.vec().norm(), dq.w()) * kRadToArcsec;
  Eigen::Vector3d z_true = q_true.conjugate() * Eigen::Vector3d::UnitZ();
  Eigen::Vector3d z_est = q_est.conjugate() * Eigen::Vector3d::UnitZ();
  e.cross_boresight_arcsec = angle_between(z_true, z_est) * kRadToArcsec;
  // Swing–twist decomposition of dq about the boresight: twist = (w, 0, 0, z) normalised.
  double tw = dq.w(), tz = dq.z();
  double n = std::hypot(tw, tz);
  e.roll_arcsec = n > 0 ? 2.0 * std::atan2(tz, tw) * kRadToArcsec : 0.0;
  return e;
}

}  // namespace startrail
