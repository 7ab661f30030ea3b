#include "startrail/geometry/rotation.h"

#include <gtest/gtest.h>

#include <cmath>

namespace startrail {
namespace {

TEST(Rotation, RaDecRoundTrip) {
  for (double ra : {0.0, 45.0, 101.287155, 279.234735, 359.9}) {
    for (double dec : {-89.0, -16.716116, 0.0, 38.783692, 89.2641}) {
      double ra2, dec2;
      unit_to_radec(radec_to_unit(ra, dec), ra2, dec2);
      EXPECT_NEAR(ra2, ra, 1e-10);
      EXPECT_NEAR(dec2, dec, 1e-10);
    }
  }
}

TEST(Rotation, AngleBetweenKnownStars) {
  // Sirius–Vega separation, hand-checked with the spherical law of cosines.
  Eigen::Vector3d sirius = radec_to_unit(101.287155, -16.716116);
  Eigen::Vector3d vega = radec_to_unit(279.234735, 38.783692);
  double d1 = -16.716116 * kDegToRad, d2 = 38.783692 * kDegToRad;
  double dra = (279.234735 - 101.287155) * kDegToRad;
  double expected =
      std::acos(std::sin(d1) * std::sin(d2) + std::cos(d1) * std::cos(d2) * std::cos(dra));
  EXPECT_NEAR(angle_between(sirius, vega), expected, 1e-12);
  EXPECT_NEAR(angle_between(sirius, sirius), 0.0, 1e-15);
}

TEST(Rotation, AttitudeFromPointingPutsStarOnBoresightAndNorthUp) {
  Eigen::Quaterniond q = attitude_from_pointing(279.234735, 38.783692, 0.0);
  Eigen::Vector3d vega_sensor = q * radec_to_unit(279.234735, 38.783692);
  EXPECT_NEAR(vega_sensor.z(), 1.0, 1e-12);
  // A star slightly north of the boresight appears at negative sensor y (up in the image).
  Eigen::Vector3d north_star = q * radec_to_unit(279.234735, 39.783692);
  EXPECT_LT(north_star.y(), 0);
  EXPECT_NEAR(north_star.x(), 0, 1e-12);
  EXPECT_NEAR(boresight_inertial(q).dot(radec_to_unit(279.234735, 38.783692)), 1.0, 1e-12);
  // Rolling by 90° keeps the boresight and turns north toward sensor x.
  Eigen::Quaterniond q90 = attitude_from_pointing(279.234735, 38.783692, 90.0);
  EXPECT_NEAR((q90 * radec_to_unit(279.234735, 38.783692)).z(), 1.0, 1e-12);
  Eigen::Vector3d n90 = q90 * radec_to_unit(279.234735, 39.783692);
  EXPECT_NEAR(std::abs(n90.x()), std::abs(north_star.y()), 1e-12);
}

TEST(Rotation, RotationVectorRoundTrip) {
  Eigen::Vector3d rv(0.3, -0.2, 1.1);
  Eigen::Vector3d back = rotation_vector_from_quaternion(quaternion_from_rotation_vector(rv));
  EXPECT_NEAR((back - rv).norm(), 0, 1e-12);
  EXPECT_NEAR(rotation_vector_from_quaternion(Eigen::Quaterniond::Identity()).norm(), 0, 0);
}

TEST(Rotation, HamiltonScalarFirstConvention) {
  // 90° about +z, scalar first: q = (cos45°, 0, 0, sin45°). Rotating the inertial x-axis
  // gives y: the vector part is (q1, q2, q3), Eigen's constructor takes (w, x, y, z).
  Eigen::Quaterniond q(std::sqrt(0.5), 0, 0, std::sqrt(0.5));
  Eigen::Vector3d v = q * Eigen::Vector3d::UnitX();
  EXPECT_NEAR((v - Eigen::Vector3d::UnitY()).norm(), 0, 1e-15);
}

TEST(AttitudeError, SplitsCrossBoresightAndRoll) {
  Eigen::Quaterniond truth = attitude_from_pointing(30.0, 20.0, 10.0);
  // Pure roll of 5″ about the sensor boresight.
  Eigen::Quaterniond roll(Eigen::AngleAxisd(5 * kArcsecToRad, Eigen::Vector3d::UnitZ()));
  AttitudeError e = attitude_error(roll * truth, truth);
  EXPECT_NEAR(e.total_arcsec, 5.0, 1e-6);
  EXPECT_NEAR(e.roll_arcsec, 5.0, 1e-6);
  EXPECT_NEAR(e.cross_boresight_arcsec, 0.0, 1e-6);
  // Pure tilt of 3″ about sensor x.
  Eigen::Quaterniond tilt(Eigen::AngleAxisd(3 * kArcsecToRad, Eigen::Vector3d::UnitX()));
  e = attitude_error(tilt * truth, truth);
  EXPECT_NEAR(e.total_arcsec, 3.0, 1e-6);
  EXPECT_NEAR(e.cross_boresight_arcsec, 3.0, 1e-6);
  EXPECT_NEAR(e.roll_arcsec, 0.0, 1e-6);
  // Sign of q does not matter.
  Eigen::Quaterniond neg = truth;
  neg.coeffs() *= -1;
  EXPECT_NEAR(attitude_error(neg, truth).total_arcsec, 0.0, 1e-6);
}

}  // namespace
}  // namespace startrail
