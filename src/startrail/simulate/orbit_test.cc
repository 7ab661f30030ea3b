#include "startrail/simulate/orbit.h"

#include <cmath>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"
#include "startrail/simulate/aberration.h"

namespace startrail {
namespace {

double energy(const OrbitState& s) {
  return 0.5 * s.velocity_km_s.squaredNorm() - kEarthMuKm3S2 / s.position_km.norm();
}

KeplerianElements elements(double a, double e, double i, double raan, double argp, double m) {
  KeplerianElements el;
  el.semi_major_axis_km = a;
  el.eccentricity = e;
  el.inclination_deg = i;
  el.raan_deg = raan;
  el.arg_perigee_deg = argp;
  el.mean_anomaly_deg = m;
  el.epoch_jd = julian_date_from_utc({2024, 3, 1, 0, 0, 0.0});
  return el;
}

TEST(KeplerOrbit, PeriodMatchesKeplersThirdLaw) {
  for (double a : {6878.137, 7000.0, 26560.0, 42164.0}) {
    KeplerOrbit orbit(elements(a, 0.01, 50, 10, 20, 30));
    const double expected = 2.0 * kPi * std::sqrt(a * a * a / 398600.4418);
    EXPECT_NEAR(orbit.period_s(), expected, 1e-9 * expected) << a;
  }
  // ~505 km class orbit: 5676.98 s ≈ 94.6 min.
  KeplerOrbit leo(KeplerianElements{});
  EXPECT_NEAR(leo.period_s(), 5677.0, 0.5);
}

TEST(KeplerOrbit, StateRepeatsAfterOnePeriod) {
  KeplerOrbit orbit(elements(10000, 0.3, 63.4, 40, 270, 12));
  const OrbitState s0 = orbit.state_at_seconds_since_epoch(100.0);
  const OrbitState s1 = orbit.state_at_seconds_since_epoch(100.0 + orbit.period_s());
  EXPECT_LT((s1.position_km - s0.position_km).norm(), 1e-7);
  EXPECT_LT((s1.velocity_km_s - s0.velocity_km_s).norm(), 1e-10);
  // The Julian-date entry point agrees with the seconds one (to JD rounding, ~40 µs × v).
  const double jd = orbit.elements().epoch_jd + 100.0 / kSecondsPerDay;
  EXPECT_LT((orbit.state_at(jd).position_km - s0.position_km).norm(), 1e-3);
}

TEST(KeplerOrbit, EnergyAndAngularMomentumConservedOverAnOrbit) {
  for (double e : {0.0, 0.001, 0.1, 0.7}) {
    const double a = 7000.0 / (1.0 - e);  // perigee at 7000 km
    KeplerOrbit orbit(elements(a, e, 97.4, 123, 45, 300));
    const OrbitState s0 = orbit.state_at_seconds_since_epoch(0);
    const double e0 = energy(s0);
    const Eigen::Vector3d h0 = s0.position_km.cross(s0.velocity_km_s);
    // Vis-viva and h = √(μ a (1−e²)).
    EXPECT_NEAR(e0, -kEarthMuKm3S2 / (2 * a), 1e-10 * std::abs(e0)) << e;
    EXPECT_NEAR(h0.norm(), std::sqrt(kEarthMuKm3S2 * a * (1 - e * e)), 1e-10 * h0.norm()) << e;
    for (int k = 1; k <= 200; ++k) {
      const OrbitState s = orbit.state_at_seconds_since_epoch(orbit.period_s() * k / 200.0);
      ASSERT_NEAR(energy(s), e0, 1e-9 * std::abs(e0)) << "e=" << e << " k=" << k;
      const Eigen::Vector3d h = s.position_km.cross(s.velocity_km_s);
      ASSERT_LT((h - h0).norm(), 1e-9 * h0.norm()) << "e=" << e << " k=" << k;
    }
  }
}

TEST(KeplerOrbit, CircularOrbitHasConstantRadiusAndSpeed) {
  const double a = 6878.137;
  KeplerOrbit orbit(elements(a, 0.0, 97.4, 200, 0, 0));
  const double v_circ = std::sqrt(kEarthMuKm3S2 / a);  // 7.6127 km/s
  EXPECT_NEAR(v_circ, 7.6127, 1e-4);
  for (int k = 0; k < 100; ++k) {
    const OrbitState s = orbit.state_at_seconds_since_epoch(57.3 * k);
    ASSERT_NEAR(s.position_km.norm(), a, 1e-9 * a);
    ASSERT_NEAR(s.velocity_km_s.norm(), v_circ, 1e-9 * v_circ);
    ASSERT_NEAR(s.position_km.dot(s.velocity_km_s), 0.0, 1e-9 * a * v_circ);
  }
}

TEST(KeplerOrbit, StateAtEpochIsPerigeeForZeroMeanAnomaly) {
  const double a = 8000.0, e = 0.1;
  const double rp = a * (1 - e);                                       // 7200 km
  const double vp = std::sqrt(kEarthMuKm3S2 / a * (1 + e) / (1 - e));  // perigee speed
  {
    // Equatorial, perigee on +x: r = (rp, 0, 0), v = (0, vp, 0).
    KeplerOrbit orbit(elements(a, e, 0, 0, 0, 0));
    const OrbitState s = orbit.state_at(orbit.elements().epoch_jd);
    EXPECT_LT((s.position_km - Eigen::Vector3d(rp, 0, 0)).norm(), 1e-8);
    EXPECT_LT((s.velocity_km_s - Eigen::Vector3d(0, vp, 0)).norm(), 1e-11);
  }
  {
    // Polar orbit, node at RA 90°, perigee at the ascending node: r along +y, moving north (+z).
    KeplerOrbit orbit(elements(a, e, 90, 90, 0, 0));
    const OrbitState s = orbit.state_at_seconds_since_epoch(0);
    EXPECT_LT((s.position_km - Eigen::Vector3d(0, rp, 0)).norm(), 1e-8);
    EXPECT_LT((s.velocity_km_s - Eigen::Vector3d(0, 0, vp)).norm(), 1e-11);
  }
  {
    // Half a period later the satellite is at apogee, opposite side.
    KeplerOrbit orbit(elements(a, e, 0, 0, 0, 0));
    const OrbitState s = orbit.state_at_seconds_since_epoch(0.5 * orbit.period_s());
    EXPECT_LT((s.position_km - Eigen::Vector3d(-a * (1 + e), 0, 0)).norm(), 1e-7);
    const double va = std::sqrt(kEarthMuKm3S2 / a * (1 - e) / (1 + e));
    EXPECT_LT((s.velocity_km_s - Eigen::Vector3d(0, -va, 0)).norm(), 1e-10);
  }
}

TEST(KeplerOrbit, VelocityIsDerivativeOfPositionAndAccelerationIsGravity) {
  for (bool j2 : {false, true}) {
    KeplerOrbit orbit(elements(8000, 0.15, 51.6, 300, 120, 33), KeplerOrbitOptions{j2});
    for (double t : {0.0, 1234.5, 4000.0, 86400.0 * 3}) {
      const double h = 0.5;
      const OrbitState sm = orbit.state_at_seconds_since_epoch(t - h);
      const OrbitState s = orbit.state_at_seconds_since_epoch(t);
      const OrbitState sp = orbit.state_at_seconds_since_epoch(t + h);
      const Eigen::Vector3d v_fd = (sp.position_km - sm.position_km) / (2 * h);
      EXPECT_LT((v_fd - s.velocity_km_s).norm(), 1e-7 * s.velocity_km_s.norm()) << t << j2;
      if (!j2) {
        const Eigen::Vector3d a_fd = (sp.velocity_km_s - sm.velocity_km_s) / (2 * h);
        const double r = s.position_km.norm();
        const Eigen::Vector3d gravity = -kEarthMuKm3S2 / (r * r * r) * s.position_km;
        EXPECT_LT((a_fd - gravity).norm(), 1e-6 * gravity.norm()) << t;
      }
    }
  }
}

TEST(KeplerEquation, ConvergesForEccentricitiesUpTo099) {
  for (double e : {0.0, 0.001, 0.1, 0.5, 0.9, 0.97, 0.99, 0.999}) {
    for (int k = -400; k <= 400; ++k) {
      const double m = k * 0.0157 + (k == 0 ? 1e-12 : 0.0);
      const double E = solve_kepler_equation(m, e);
      ASSERT_NEAR(E - e * std::sin(E), m, 2e-15 * std::max(1.0, std::abs(m)))
          << "e=" << e << " M=" << m;
    }
    // Near perigee (M → 0), where Newton from a poor start diverges for high e.
    for (double m : {1e-10, 1e-6, -1e-4, 1e-3, kPi - 1e-9, -kPi, 2 * kPi + 0.3, -20.0}) {
      const double E = solve_kepler_equation(m, e);
      ASSERT_NEAR(E - e * std::sin(E), m, 2e-15 * std::max(1.0, std::abs(m)))
          << "e=" << e << " M=" << m;
    }
  }
  EXPECT_THROW(solve_kepler_equation(1.0, 1.0), Error);
  EXPECT_THROW(solve_kepler_equation(std::nan(""), 0.1), Error);
}

TEST(KeplerianElements, ValidateRejectsImpossibleOrbits) {
  using ::testing::HasSubstr;
  KeplerianElements ok;
  EXPECT_NO_THROW(ok.validate());
  auto expect_error = [](KeplerianElements el, const std::string& what) {
    try {
      el.validate();
      ADD_FAILURE() << "accepted: " << what;
    } catch (const Error& err) {
      EXPECT_THAT(err.what(), HasSubstr(what));
    }
    EXPECT_THROW(KeplerOrbit{el}, Error);
  };
  KeplerianElements el;
  el.eccentricity = 1.0;
  expect_error(el, "eccentricity");
  el.eccentricity = 1.5;
  expect_error(el, "eccentricity");
  el.eccentricity = -0.01;
  expect_error(el, "eccentricity");
  el = {};
  el.semi_major_axis_km = 6400;  // perigee 15 km above the equator
  expect_error(el, "perigee");
  el = {};
  el.semi_major_axis_km = 7000;
  el.eccentricity = 0.1;  // rp = 6300 km: inside the Earth
  expect_error(el, "perigee");
  el = {};
  el.semi_major_axis_km = std::numeric_limits<double>::quiet_NaN();
  expect_error(el, "semi_major_axis_km");
  el = {};
  el.semi_major_axis_km = std::numeric_limits<double>::infinity();
  expect_error(el, "semi_major_axis_km");
  el = {};
  el.mean_anomaly_deg = std::numeric_limits<double>::infinity();
  expect_error(el, "mean_anomaly_deg");
  el = {};
  el.inclination_deg = 181;
  expect_error(el, "inclination_deg");
  el = {};
  el.epoch_jd = std::nan("");
  expect_error(el, "epoch_jd");
  // Exactly at the 100 km floor is accepted.
  el = {};
  el.semi_major_axis_km = kEarthRadiusKm + 100.0;
  el.eccentricity = 0;
  EXPECT_NO_THROW(el.validate());
}

TEST(KeplerOrbit, J2SecularDriftMakesTheDefaultOrbitSunSynchronous) {
  KeplerOrbit orbit(KeplerianElements{}, KeplerOrbitOptions{true});
  // Sun-synchronous: the node follows the mean Sun, 360° per tropical year (365.2422 d).
  const double raan_deg_per_day = orbit.raan_rate_rad_s() * kRadToDeg * kSecondsPerDay;
  EXPECT_NEAR(raan_deg_per_day, 360.0 / 365.2422, 0.01);
  // Over 10 days the plane turns by ~9.86° (the node of the state follows).
  const OrbitSample s = orbit.sample_at_seconds_since_epoch(10 * kSecondsPerDay);
  EXPECT_NEAR(s.raan_rad * kRadToDeg, 10 * raan_deg_per_day, 1e-9);
  const Eigen::Vector3d h = s.state.position_km.cross(s.state.velocity_km_s);
  const double node_ra = std::atan2(h.x(), -h.y()) * kRadToDeg;  // ĥ = (sin i sinΩ, −sin i cosΩ, ·)
  EXPECT_NEAR(node_ra, 10 * raan_deg_per_day, 1e-3);
  // Without J2 the node is fixed.
  KeplerOrbit two_body(KeplerianElements{});
  EXPECT_EQ(two_body.raan_rate_rad_s(), 0.0);
}

TEST(Zy3LikeOrbit, AltitudeInclinationAndDescendingNodeAt1030) {
  const double epoch = julian_date_from_utc({2021, 6, 21, 3, 32, 0.0});
  const KeplerianElements el = zy3_like_orbit(epoch);
  EXPECT_DOUBLE_EQ(el.inclination_deg, 97.4);
  KeplerOrbit orbit(el);
  double r_min = 1e9, r_max = 0;
  for (int k = 0; k < 400; ++k) {
    const double r =
        orbit.state_at_seconds_since_epoch(orbit.period_s() * k / 400).position_km.norm();
    r_min = std::min(r_min, r);
    r_max = std::max(r_max, r);
  }
  EXPECT_NEAR(r_min - kEarthRadiusKm, 500.0 - 6.878, 0.01);  // perigee altitude 493.1 km
  EXPECT_NEAR(r_max - kEarthRadiusKm, 500.0 + 6.878, 0.01);  // apogee altitude 506.9 km
  // Inclination from the state: cos i = h_z / |h|.
  const OrbitState s0 = orbit.state_at_seconds_since_epoch(0);
  const Eigen::Vector3d h = s0.position_km.cross(s0.velocity_km_s);
  EXPECT_NEAR(std::acos(h.z() / h.norm()) * kRadToDeg, 97.4, 1e-9);
  // Find the descending node (z goes + → −) and check its local solar time.
  double lo = 0, hi = 0;
  for (int k = 0; k < 400; ++k) {
    const double t0 = orbit.period_s() * k / 400, t1 = orbit.period_s() * (k + 1) / 400;
    if (orbit.state_at_seconds_since_epoch(t0).position_km.z() > 0 &&
        orbit.state_at_seconds_since_epoch(t1).position_km.z() <= 0) {
      lo = t0;
      hi = t1;
      break;
    }
  }
  ASSERT_GT(hi, 0);
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (orbit.state_at_seconds_since_epoch(mid).position_km.z() > 0 ? lo : hi) = mid;
  }
  const double jd_dn = epoch + lo / kSecondsPerDay;
  const double lt =
      local_solar_time_hours(orbit.state_at_seconds_since_epoch(lo).position_km, jd_dn);
  EXPECT_NEAR(lt, 10.5, 1.0 / 60.0);  // within a minute
  // Ascending node is 12 h later in local time.
  EXPECT_NEAR(std::fmod(el.raan_deg - sun_right_ascension_deg(epoch) + 720.0, 360.0), 157.5, 1e-9);
}

}  // namespace
}  // namespace startrail
