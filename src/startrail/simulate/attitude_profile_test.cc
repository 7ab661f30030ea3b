#include "startrail/simulate/attitude_profile.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"
#include "startrail/simulate/aberration.h"
#include "startrail/simulate/orbit.h"

namespace startrail {
namespace {

const double kEpoch = julian_date_from_utc({2024, 3, 20, 6, 0, 0.0});

KeplerOrbit zy3_orbit() { return KeplerOrbit(zy3_like_orbit(kEpoch)); }

// Angular velocity (sensor components) from the attitude alone: with dq/dt = −½ ω ⊗ q,
// log(q(t+h) q(t−h)*) = −2hω + O(h³); Richardson over h and 2h removes the h² term.
Eigen::Vector3d finite_difference_rate(const AttitudeProfile& p, double t, double h) {
  auto central = [&](double step) {
    const Eigen::Quaterniond dq =
        p.sensor_attitude(t + step) * p.sensor_attitude(t - step).conjugate();
    return Eigen::Vector3d(-rotation_vector_from_quaternion(dq) / (2.0 * step));
  };
  return (4.0 * central(h) - central(2.0 * h)) / 3.0;
}

void expect_rate_is_derivative(const AttitudeProfile& p, double h, double rel_tol) {
  for (double t : {0.0, 0.37, 12.5, 100.0, 1234.567, 5000.0}) {
    const Eigen::Vector3d w = p.angular_velocity_sensor(t);
    const Eigen::Vector3d w_fd = finite_difference_rate(p, t, h);
    ASSERT_GT(w.norm(), 0);
    EXPECT_LT((w_fd - w).norm(), rel_tol * w.norm())
        << "t=" << t << " w=" << w.transpose() << " fd=" << w_fd.transpose();
  }
}

TEST(AttitudeProfile, EarthPointingRateIsExactDerivative) {
  AttitudeProfile p({}, zy3_orbit(), kEpoch + 0.01);
  expect_rate_is_derivative(p, 0.05, 1e-9);
  // Strongly eccentric orbit with J2 secular drift: the rate still includes everything.
  KeplerianElements el;
  el.semi_major_axis_km = 12000;
  el.eccentricity = 0.4;
  el.inclination_deg = 63.4;
  el.raan_deg = 30;
  AttitudeProfile q({}, KeplerOrbit(el, KeplerOrbitOptions{true}), el.epoch_jd);
  expect_rate_is_derivative(q, 0.05, 1e-9);
}

TEST(AttitudeProfile, SlewAndJitterRatesAreExactDerivatives) {
  AttitudeProfileOptions o;
  o.slew_rate_body = Eigen::Vector3d(0.002, -0.01, 0.004);
  AttitudeProfile slew(o, zy3_orbit(), kEpoch);
  expect_rate_is_derivative(slew, 0.01, 1e-9);

  o.jitter_rad = 20e-6;  // 4″ RMS
  o.jitter_frequency_hz = 2.0;
  AttitudeProfile jitter(o, zy3_orbit(), kEpoch);
  expect_rate_is_derivative(jitter, 1e-3, 1e-9);

  // Large jitter (0.2 rad), where the SO(3) Jacobian differs clearly from identity.
  AttitudeProfileOptions big;
  big.pointing = AttitudeProfileOptions::Pointing::kInertial;
  big.inertial_attitude = attitude_from_pointing(120, -30, 10);
  big.jitter_rad = 0.2;
  big.jitter_frequency_hz = 0.5;
  big.slew_rate_body = Eigen::Vector3d(0.01, 0.0, -0.02);
  AttitudeProfile large(big, zy3_orbit(), kEpoch);
  expect_rate_is_derivative(large, 1e-3, 1e-9);
}

TEST(AttitudeProfile, EarthPointingRateIsOrbitalMeanMotion) {
  // Circular orbit: |ω| = n exactly, about −y_body (minus orbit normal).
  KeplerianElements el = zy3_like_orbit(kEpoch);
  el.eccentricity = 0;
  KeplerOrbit circular(el);
  AttitudeProfile p({}, circular, kEpoch);
  const double n = std::sqrt(kEarthMuKm3S2 / std::pow(el.semi_major_axis_km, 3));
  EXPECT_NEAR(n * kRadToDeg, 360.0 / 5676.98, 1e-5);  // 0.06341 °/s
  for (double t : {0.0, 1000.0, 3000.0}) {
    EXPECT_NEAR(p.angular_rate_deg_s(t), n * kRadToDeg, 1e-12);
    EXPECT_LT((p.angular_velocity_body(t) - Eigen::Vector3d(0, -n, 0)).norm(), 1e-15);
  }
  // e = 0.001: ω = h / r² varies by ±2e around n.
  AttitudeProfile q({}, zy3_orbit(), kEpoch);
  for (int k = 0; k < 50; ++k) {
    const double t = 5677.0 * k / 50;
    EXPECT_NEAR(q.angular_rate_deg_s(t) / (n * kRadToDeg), 1.0, 2.1e-3);
  }
}

TEST(AttitudeProfile, LvlhAxesAreNadirAlongTrackAndMinusOrbitNormal) {
  AttitudeProfileOptions o;
  o.body_to_sensor = Eigen::Quaterniond::Identity();
  KeplerianElements el = zy3_like_orbit(kEpoch);
  el.eccentricity = 0;
  AttitudeProfile p(o, KeplerOrbit(el), kEpoch);
  for (double t : {0.0, 777.0, 4321.0}) {
    const OrbitState s = p.orbit_state(t);
    const Eigen::Quaterniond q = p.body_attitude(t);
    const Eigen::Vector3d h = s.position_km.cross(s.velocity_km_s).normalized();
    EXPECT_LT((q * (-s.position_km.normalized()) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
    EXPECT_LT((q * s.velocity_km_s.normalized() - Eigen::Vector3d::UnitX()).norm(), 1e-12);
    EXPECT_LT((q * (-h) - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  }
}

TEST(AttitudeProfile, DefaultBoresightNeverSeesTheEarth) {
  AttitudeProfile p({}, zy3_orbit(), kEpoch);
  double min_margin_deg = 1e9;
  for (int k = 0; k < 720; ++k) {
    const double t = p.orbit().period_s() * k / 720.0;
    const OrbitState s = p.orbit_state(t);
    const double r = s.position_km.norm();
    const double earth_radius_deg = std::asin(kEarthRadiusKm / r) * kRadToDeg;  // ~68°
    const double off_nadir_deg = angle_between(p.boresight_inertial(t), -s.position_km) * kRadToDeg;
    // Mounting: 45° from zenith → 135° from nadir, constant in Earth pointing.
    ASSERT_NEAR(off_nadir_deg, 180.0 - kDefaultSensorZenithTiltDeg, 1e-9);
    ASSERT_GT(earth_radius_deg, 67.5);
    ASSERT_LT(earth_radius_deg, 68.5);
    min_margin_deg = std::min(min_margin_deg, off_nadir_deg - earth_radius_deg);
    ASSERT_NEAR(p.earth_limb_margin_deg(t), off_nadir_deg - earth_radius_deg, 1e-9);
  }
  EXPECT_GT(min_margin_deg, 60.0);  // ≈ 66.8° above the limb
}

TEST(AttitudeProfile, NadirLookingSensorSeesTheEarth) {
  AttitudeProfileOptions o;
  o.body_to_sensor = Eigen::Quaterniond::Identity();  // sensor +z = body +z = nadir
  AttitudeProfile p(o, zy3_orbit(), kEpoch);
  const double r = p.orbit_state(100).position_km.norm();
  EXPECT_NEAR(p.earth_limb_margin_deg(100), -std::asin(kEarthRadiusKm / r) * kRadToDeg, 1e-9);
  EXPECT_LT(p.earth_limb_margin_deg(100), -67.0);
}

TEST(AttitudeProfile, QuaternionIsCanonical) {
  AttitudeProfile p({}, zy3_orbit(), kEpoch);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Quaterniond q = p.sensor_attitude(57.0 * k);
    ASSERT_GE(q.w(), 0.0);
    ASSERT_NEAR(q.norm(), 1.0, 1e-15);
  }
}

TEST(AttitudeProfile, DefaultMountingTiltsAwayFromTheSunForThe1030Orbit) {
  // Sun on the +orbit-normal side (β ≈ +20°) → boresight tilted towards −ĥ keeps it far away.
  for (const UtcTime& when : {UtcTime{2024, 3, 20, 6, 0, 0.0}, UtcTime{2024, 6, 21, 0, 0, 0.0},
                              UtcTime{2024, 12, 21, 0, 0, 0.0}}) {
    const double jd = julian_date_from_utc(when);
    AttitudeProfile p({}, KeplerOrbit(zy3_like_orbit(jd)), jd);
    double min_sun_deg = 180;
    for (int k = 0; k < 360; ++k) {
      const double t = p.orbit().period_s() * k / 360.0;
      min_sun_deg = std::min(
          min_sun_deg,
          angle_between(p.boresight_inertial(t), sun_direction_eci(p.julian_date(t))) * kRadToDeg);
    }
    EXPECT_GT(min_sun_deg, 55.0) << when.month;
  }
}

TEST(AttitudeProfile, InertialWithoutSlewIsStill) {
  AttitudeProfileOptions o;
  o.pointing = AttitudeProfileOptions::Pointing::kInertial;
  o.inertial_attitude = attitude_from_pointing(83.6, 22.0, 30.0);
  AttitudeProfile p(o, zy3_orbit(), kEpoch);
  const Eigen::Quaterniond expected = o.body_to_sensor * o.inertial_attitude;
  for (double t : {0.0, 1.0, 1000.0}) {
    EXPECT_EQ(p.angular_velocity_sensor(t), Eigen::Vector3d::Zero());
    EXPECT_EQ(p.angular_rate_deg_s(t), 0.0);
    EXPECT_LT(attitude_error(p.sensor_attitude(t), expected).total_arcsec, 1e-9);
  }
}

TEST(AttitudeProfile, InertialSlewTurnsAtTheGivenRate) {
  AttitudeProfileOptions o;
  o.pointing = AttitudeProfileOptions::Pointing::kInertial;
  o.body_to_sensor = Eigen::Quaterniond::Identity();
  o.slew_rate_body = Eigen::Vector3d(0.0, 0.5, 0.0) * kDegToRad;  // 0.5 °/s about body y
  AttitudeProfile p(o, zy3_orbit(), kEpoch);
  EXPECT_NEAR(p.angular_rate_deg_s(3.0), 0.5, 1e-12);
  EXPECT_LT((p.angular_velocity_sensor(3.0) - o.slew_rate_body).norm(), 1e-15);
  // After 10 s the boresight (+z) has turned 5° about +y: towards +x (right-hand rule).
  const Eigen::Vector3d z10 = p.boresight_inertial(10.0);
  EXPECT_NEAR(z10.x(), std::sin(5.0 * kDegToRad), 1e-12);
  EXPECT_NEAR(z10.z(), std::cos(5.0 * kDegToRad), 1e-12);
  EXPECT_NEAR(attitude_error(p.sensor_attitude(10.0), p.sensor_attitude(0.0)).total_arcsec,
              5.0 * 3600.0, 1e-6);
}

TEST(AttitudeProfile, JitterHasRequestedRmsAndIsSeeded) {
  AttitudeProfileOptions o;
  o.pointing = AttitudeProfileOptions::Pointing::kInertial;
  o.jitter_rad = 5e-6;
  o.jitter_frequency_hz = 3.0;
  o.seed = 42;
  AttitudeProfile p(o, zy3_orbit(), kEpoch);
  Eigen::Vector3d sum_sq = Eigen::Vector3d::Zero();
  const int n = 200000;
  for (int k = 0; k < n; ++k) sum_sq += p.jitter_angle(k * 0.01).cwiseAbs2();  // 2000 s
  const Eigen::Vector3d rms = (sum_sq / n).cwiseSqrt();
  for (int axis = 0; axis < 3; ++axis) EXPECT_NEAR(rms[axis] / o.jitter_rad, 1.0, 0.03) << axis;
  // Same seed → identical; other seed → different; zero amplitude → no jitter.
  AttitudeProfile same(o, zy3_orbit(), kEpoch);
  EXPECT_EQ(same.jitter_angle(1.234), p.jitter_angle(1.234));
  o.seed = 43;
  AttitudeProfile other(o, zy3_orbit(), kEpoch);
  EXPECT_GT((other.jitter_angle(1.234) - p.jitter_angle(1.234)).norm(), 1e-8);
  o.jitter_rad = 0;
  AttitudeProfile none(o, zy3_orbit(), kEpoch);
  EXPECT_EQ(none.jitter_angle(1.234), Eigen::Vector3d::Zero());
  EXPECT_EQ(none.angular_velocity_sensor(1.234), Eigen::Vector3d::Zero());
}

TEST(AttitudeProfile, StarSensorMountingGeometry) {
  const Eigen::Quaterniond m = star_sensor_mounting(45.0, 90.0);
  // Boresight in body components: 45° from zenith (−z) towards +y.
  const Eigen::Vector3d bore = m.conjugate() * Eigen::Vector3d::UnitZ();
  EXPECT_LT((bore - Eigen::Vector3d(0, std::sqrt(0.5), -std::sqrt(0.5))).norm(), 1e-15);
  EXPECT_LT((m.conjugate() * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitX()).norm(), 1e-15);
  // Tilt 0 → zenith; azimuth 0 → towards +x.
  EXPECT_LT(((star_sensor_mounting(0.0).conjugate() * Eigen::Vector3d::UnitZ()) +
             Eigen::Vector3d::UnitZ())
                .norm(),
            1e-15);
  const Eigen::Vector3d b0 = star_sensor_mounting(30.0, 0.0).conjugate() * Eigen::Vector3d::UnitZ();
  EXPECT_LT((b0 - Eigen::Vector3d(0.5, 0, -std::sqrt(0.75))).norm(), 1e-15);
}

TEST(AttitudeProfile, ValidatesOptions) {
  auto expect_error = [](AttitudeProfileOptions o, const std::string& field) {
    try {
      AttitudeProfile p(o, zy3_orbit(), kEpoch);
      ADD_FAILURE() << "accepted bad " << field;
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(field));
    }
  };
  AttitudeProfileOptions o;
  o.jitter_rad = -1e-6;
  expect_error(o, "jitter_rad");
  o = {};
  o.jitter_frequency_hz = 0;
  expect_error(o, "jitter_frequency_hz");
  o = {};
  o.slew_rate_body.x() = std::nan("");
  expect_error(o, "slew_rate_body");
  o = {};
  o.body_to_sensor = Eigen::Quaterniond(2, 0, 0, 0);
  expect_error(o, "body_to_sensor");
  o = {};
  o.inertial_attitude = Eigen::Quaterniond(0, 0, 0, 0);
  expect_error(o, "inertial_attitude");
  AttitudeProfile ok({}, zy3_orbit(), kEpoch);
  EXPECT_THROW(ok.sensor_attitude(std::nan("")), Error);
}

}  // namespace
}  // namespace startrail
