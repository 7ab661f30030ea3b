// Cost of the satellite-motion primitives the renderer calls per frame / per star.
#include <benchmark/benchmark.h>

#include "startrail/geometry/time.h"
#include "startrail/simulate/aberration.h"
#include "startrail/simulate/attitude_profile.h"
#include "startrail/simulate/orbit.h"

namespace {

using namespace startrail;

const double kEpoch = julian_date_from_utc({2024, 3, 20, 6, 0, 0.0});

void BM_OrbitState(benchmark::State& state) {
  KeplerOrbit orbit(zy3_like_orbit(kEpoch), KeplerOrbitOptions{true});
  double t = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(orbit.state_at_seconds_since_epoch(t));
    t += 0.01;
  }
}
BENCHMARK(BM_OrbitState);

void BM_SensorAttitude(benchmark::State& state) {
  AttitudeProfileOptions o;
  o.jitter_rad = state.range(0) ? 5e-6 : 0.0;
  o.slew_rate_body = Eigen::Vector3d(0, 1e-3, 0);
  AttitudeProfile p(o, KeplerOrbit(zy3_like_orbit(kEpoch)), kEpoch);
  double t = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.sensor_attitude(t));
    t += 0.001;
  }
}
BENCHMARK(BM_SensorAttitude)->Arg(0)->Arg(1);

void BM_AngularVelocity(benchmark::State& state) {
  AttitudeProfileOptions o;
  o.jitter_rad = 5e-6;
  AttitudeProfile p(o, KeplerOrbit(zy3_like_orbit(kEpoch)), kEpoch);
  double t = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.angular_velocity_sensor(t));
    t += 0.001;
  }
}
BENCHMARK(BM_AngularVelocity);

void BM_Aberrate(benchmark::State& state) {
  const Eigen::Vector3d v = earth_velocity_km_s(kEpoch) + Eigen::Vector3d(0, 7.6, 0);
  Eigen::Vector3d star(0.3, -0.5, 0.8);
  for (auto _ : state) {
    benchmark::DoNotOptimize(aberrate(star, v));
    star.x() += 1e-9;
  }
}
BENCHMARK(BM_Aberrate);

void BM_EarthVelocity(benchmark::State& state) {
  double jd = kEpoch;
  for (auto _ : state) {
    benchmark::DoNotOptimize(earth_velocity_km_s(jd));
    jd += 1e-5;
  }
}
BENCHMARK(BM_EarthVelocity);

}  // namespace
