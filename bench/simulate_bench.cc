// Speed of the imaging simulator: a 1024 × 1024 frame with ≈ 30 smeared stars (target:
// ≤ 10 ms median on one core, signal + noise), and its parts.
#include <benchmark/benchmark.h>

#include <random>

#include "startrail/geometry/rotation.h"
#include "startrail/simulate/fast_random.h"
#include "startrail/simulate/frame_renderer.h"
#include "startrail/simulate/noise.h"

namespace startrail {
namespace {

// The paper's sensor, inertial pointing, slewing 1°/s across the boresight (≈ 5 px smear in
// 0.1 s), 30 stars of V 2–6 spread over the field.
FrameRenderer make_renderer(NoiseMode mode) {
  ScenarioConfig c = scenario_preset("paper");
  c.attitude.pointing = AttitudeProfileOptions::Pointing::kInertial;
  c.attitude.inertial_attitude = attitude_from_pointing(80.0, 20.0, 0.0);
  c.attitude.body_to_sensor = Eigen::Quaterniond::Identity();
  c.attitude.slew_rate_body = Eigen::Vector3d(0.6, 0.8, 0.0) * kDegToRad;
  c.noise.mode = mode;
  std::vector<CatalogStar> stars;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> px(30, 994), mag(2, 6);
  for (int i = 0; i < 30; ++i) {
    const Eigen::Vector3d v = c.camera.pixel_to_direction({px(rng), px(rng)});
    CatalogStar s;
    s.hip = i + 1;
    unit_to_radec(c.attitude.inertial_attitude.conjugate() * v, s.ra_deg, s.dec_deg);
    s.vmag = mag(rng);
    stars.push_back(s);
  }
  return FrameRenderer(c, StarCatalog::from_stars(stars));
}

void BM_RenderSignal30SmearedStars(benchmark::State& state) {
  const FrameRenderer r = make_renderer(NoiseMode::kNone);
  std::vector<StarTruth> st;
  FrameTruth ft;
  for (auto _ : state) {
    Image img = r.render_signal(0, &st, &ft);
    benchmark::DoNotOptimize(img.data.data());
  }
  state.counters["stars"] = static_cast<double>(st.size());
  state.counters["smear_px"] = ft.max_smear_px;
  state.counters["substeps"] = ft.substeps;
}
BENCHMARK(BM_RenderSignal30SmearedStars)->Unit(benchmark::kMillisecond)->MinTime(1.0);

void BM_RenderFrame(benchmark::State& state) {
  const auto mode = static_cast<NoiseMode>(state.range(0));
  const FrameRenderer r = make_renderer(mode);
  int frame = 0;
  for (auto _ : state) {
    Image img = r.render(frame++ % 4);
    benchmark::DoNotOptimize(img.data.data());
  }
  state.SetLabel(to_string(mode));
}
BENCHMARK(BM_RenderFrame)
    ->Arg(static_cast<int>(NoiseMode::kPhysical))
    ->Arg(static_cast<int>(NoiseMode::kSnr))
    ->Arg(static_cast<int>(NoiseMode::kNone))
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);

void BM_SensorModel1M(benchmark::State& state) {
  const auto mode = static_cast<NoiseMode>(state.range(0));
  SensorOptions s;
  Image signal(1024, 1024, 0.0f);
  for (int i = 0; i < 3000; ++i) signal.data[static_cast<std::size_t>(i) * 349] = 500.0f;
  FastRng rng(1, 0);
  for (auto _ : state) {
    state.PauseTiming();
    Image img = signal;
    state.ResumeTiming();
    apply_sensor_model(img, 12.0, s, mode, 150.0, rng);
    benchmark::DoNotOptimize(img.data.data());
  }
  state.SetLabel(to_string(mode));
}
BENCHMARK(BM_SensorModel1M)
    ->Arg(static_cast<int>(NoiseMode::kPhysical))
    ->Arg(static_cast<int>(NoiseMode::kSnr))
    ->Unit(benchmark::kMillisecond);

void BM_ZigguratNormal1M(benchmark::State& state) {
  FastRng rng(2, 0);
  for (auto _ : state) {
    double s = 0;
    for (int i = 0; i < (1 << 20); ++i) s += rng.normal();
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ZigguratNormal1M)->Unit(benchmark::kMillisecond);

void BM_StdNormalDistribution1M(benchmark::State& state) {
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n01;
  for (auto _ : state) {
    double s = 0;
    for (int i = 0; i < (1 << 20); ++i) s += n01(rng);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_StdNormalDistribution1M)->Unit(benchmark::kMillisecond);

void BM_PoissonTable1M(benchmark::State& state) {
  FastRng rng(3, 0);
  const PoissonTable t(static_cast<double>(state.range(0)));
  for (auto _ : state) {
    std::int64_t s = 0;
    for (int i = 0; i < (1 << 20); ++i) s += t.sample(rng);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_PoissonTable1M)->Arg(12)->Arg(1000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace startrail
