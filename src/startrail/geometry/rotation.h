#pragma once
// Directions, rotations and attitude errors.
//
// Quaternion convention (DESIGN.md): Hamilton, scalar first (q0, q1, q2, q3). The attitude
// quaternion q maps inertial (ICRS/J2000) components to sensor components:
//   v_sensor = q ⊗ v_inertial ⊗ q*   — with Eigen: Quaterniond q(q0, q1, q2, q3);
//                                      Vector3d v_sensor = q * v_inertial;
// Angles: radians in the API unless a name says _deg or _arcsec.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace startrail {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;
constexpr double kRadToArcsec = 180.0 / kPi * 3600.0;
constexpr double kArcsecToRad = kPi / 180.0 / 3600.0;

// Unit vector of right ascension / declination (degrees), ICRS axes.
Eigen::Vector3d radec_to_unit(double ra_deg, double dec_deg);
// Right ascension in [0, 360) and declination in [−90, 90], degrees, of any non-zero vector.
void unit_to_radec(const Eigen::Vector3d& v, double& ra_deg, double& dec_deg);
// Angle between two directions, radians (robust for tiny and near-π angles).
double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// Attitude whose boresight (+z sensor) points at (ra, dec), with `roll_deg` about the
// boresight. Roll 0: sensor +y axis points towards the north celestial pole side
// (−y toward north in the image, i.e. north is "up" in a y-down image).
Eigen::Quaterniond attitude_from_pointing(double ra_deg, double dec_deg, double roll_deg);
// Boresight direction (sensor +z) in inertial components.
Eigen::Vector3d boresight_inertial(const Eigen::Quaterniond& q_inertial_to_sensor);

// Quaternion of the rotation by |rotvec| radians about rotvec.
Eigen::Quaterniond quaternion_from_rotation_vector(const Eigen::Vector3d& rotvec);
// Inverse of the above (angle in [0, π]).
Eigen::Vector3d rotation_vector_from_quaternion(const Eigen::Quaterniond& q);

// Error of an estimated attitude against the truth, both inertial→sensor.
struct AttitudeError {
  double total_arcsec = 0;            // rotation angle of q_est ⊗ q_true*
  double cross_boresight_arcsec = 0;  // angle between the two boresights
  double roll_arcsec = 0;             // signed twist about the boresight
};
AttitudeError attitude_error(const Eigen::Quaterniond& q_est, const Eigen::Quaterniond& q_true);

}  // namespace startrail
