// Speed of the kinematic correction model (correct/kinematic_model.h) on one core.
// Targets (issue 8): one fit of 30 trajectories × 240 frames ≤ 20 ms; streaming ≤ 50 µs per
// frame. Data: the paper's sensor on an inertial attitude slewing 0.02 °/s (every star stays
// in the field for the 240 frames), centroid σ 0.1 px, the 30 longest trajectories.
#include <benchmark/benchmark.h>

#include <algorithm>

#include "startrail/correct/kinematic_model.h"
#include "startrail/correct/kinematic_test_data.h"

namespace startrail {
namespace {

struct BenchData {
  ScenarioConfig config;
  std::vector<Trajectory> trajectories;
};

const BenchData& data() {
  static const BenchData d = [] {
    BenchData b;
    b.config = scenario_preset("paper");
    b.config.attitude.pointing = AttitudeProfileOptions::Pointing::kInertial;
    b.config.attitude.inertial_attitude = attitude_from_pointing(80.0, 10.0, 0.0);
    b.config.attitude.body_to_sensor = Eigen::Quaterniond::Identity();
    b.config.attitude.slew_rate_body = Eigen::Vector3d(0.015, 0.01, 0.005) * kDegToRad;
    b.config.imaging.frames = 240;
    b.config.noise.mode = NoiseMode::kPhysical;
    b.config.points.centroid_sigma_px = 0.1;
    auto c = testing::simulate_case(b.config, testing::random_sky(12000, 3));
    std::sort(c.trajectories.begin(), c.trajectories.end(),
              [](const Trajectory& x, const Trajectory& y) { return x.size() > y.size(); });
    c.trajectories.resize(std::min<std::size_t>(30, c.trajectories.size()));
    b.trajectories = c.trajectories;
    return b;
  }();
  return d;
}

KinematicTiming timing() {
  return {data().config.imaging.exposure_s, data().config.imaging.line_time_s};
}

void fit(benchmark::State& state, int min_order, int max_order) {
  const BenchData& d = data();
  KinematicOptions o;
  o.min_rate_order = min_order;
  o.max_rate_order = max_order;
  std::size_t points = 0;
  for (const auto& t : d.trajectories) points += t.size();
  KinematicSummary summary;
  for (auto _ : state) {
    KinematicResult r = correct_kinematic(d.trajectories, d.config.camera, timing(), o);
    benchmark::DoNotOptimize(r.points.data());
    summary = r.summary;
  }
  state.counters["order"] = summary.rate_order;
  state.counters["iterations"] = summary.iterations;
  state.counters["trajectories"] = static_cast<double>(d.trajectories.size());
  state.counters["points"] = static_cast<double>(points);
}

// Baselines: constant rate only; rate + drift only (no order selection).
void BM_KinematicFitConstantRate(benchmark::State& s) { fit(s, 1, 1); }
void BM_KinematicFitOrder2(benchmark::State& s) { fit(s, 2, 2); }
// Default: orders 3..4 by the information criterion (KinematicOptions' defaults).
void BM_KinematicFit30x240(benchmark::State& s) {
  const KinematicOptions defaults;
  fit(s, defaults.min_rate_order, defaults.max_rate_order);
}

void BM_KinematicStreamPerFrame(benchmark::State& state) {
  const BenchData& d = data();
  KinematicOptions o;
  o.window_frames = static_cast<int>(state.range(0));
  o.overlap_frames = static_cast<int>(state.range(1));
  std::map<int, std::vector<TrackedPoint>> frames;
  std::map<int, double> times;
  for (const auto& t : d.trajectories)
    for (const auto& p : t.points) {
      frames[p.frame].push_back({t.id, p});
      times[p.frame] = p.time_s;
    }
  for (auto _ : state) {
    KinematicStream stream(d.config.camera, timing(), o);
    for (const auto& [f, pts] : frames) stream.add_frame(f, times[f], pts);
    stream.finish();
    benchmark::DoNotOptimize(stream.take_points().data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * frames.size()));
  state.counters["us_per_frame"] = benchmark::Counter(
      static_cast<double>(frames.size()) * 1e-6,
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

BENCHMARK(BM_KinematicFitConstantRate)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KinematicFitOrder2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KinematicFit30x240)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_KinematicStreamPerFrame)
    ->Args({60, 20})
    ->Args({120, 30})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace startrail
