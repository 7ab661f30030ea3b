// Ellipsoid model speed (issue 6 §4). Targets: correcting one point <= 2 µs median on one core
// (the paper: 0.259 s per point in MATLAB); fitting the model on 26 trajectories of 120
// samples <= 1 ms. Scene: a rigidly rotating camera with the paper's sensor (exact conic
// trajectories, 0.3 px noise), see src/startrail/correct/synthetic_rotation_test_util.h.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "startrail/correct/conic.h"
#include "startrail/correct/ellipsoid_model.h"
#include "startrail/correct/synthetic_rotation_test_util.h"

namespace {

using startrail::EllipsoidModel;

std::vector<startrail::Trajectory> scene(int stars, int frames) {
  startrail::testing::RotationScene sc;
  sc.stars = stars;
  sc.frames = frames;
  sc.noise_px = 0.3;
  sc.seed = 3;
  return startrail::testing::measured(startrail::testing::make_rotation_scene(sc));
}

// Baseline for the load of the (shared) machine: 100 dependent square roots and divisions.
// Quote the ratio of a benchmark to this one from the same run.
void BM_Baseline100SqrtDiv(benchmark::State& state) {
  double x = 2;
  for (auto _ : state) {
    for (int i = 0; i < 100; ++i) x = std::sqrt(x + 1.0) / 1.0000001;
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_Baseline100SqrtDiv)->Unit(benchmark::kNanosecond);

// One conic pair with four real intersections (an ellipse and a hyperbola at pixel scale).
void BM_IntersectConics(benchmark::State& state) {
  const startrail::Conic e{1.0 / 9e4,   0,          1.0 / 4e4,
                           -1000 / 9e4, -800 / 4e4, 2.5e5 / 9e4 + 1.6e5 / 4e4 - 1};
  const startrail::Conic h{1e-4, 0, -1e-4, -0.1, 0.08, 8};  // (x−500)² − (y−400)² = 100²
  const startrail::ConicFrame frame{511.5, 511.5, 512};
  int n = 0;
  for (auto _ : state) {
    const auto r = startrail::intersect_conics(e, h, frame);
    n = r.count;
    benchmark::DoNotOptimize(r);
  }
  state.counters["points"] = n;
}
BENCHMARK(BM_IntersectConics)->Unit(benchmark::kNanosecond);

// Step 5 for one point: 15 conic intersections, filtering, averaging (κ_A given).
void BM_CorrectPoint(benchmark::State& state) {
  const auto tracks = scene(10, 240);
  const EllipsoidModel model = EllipsoidModel::fit(tracks);
  std::vector<startrail::TrajectoryFit> fits;
  for (const auto& t : tracks) fits.push_back(startrail::fit_trajectory(t, model.fit_options()));
  std::size_t k = 0;
  int corrected = 0, total = 0;
  for (auto _ : state) {
    const auto& f = fits[k++ % fits.size()];
    const auto c = model.correct_point(f.x_bar, f.y_bar, f.coefficients(), 2.0);
    corrected += c.status == startrail::CorrectionStatus::kCorrected;
    ++total;
    benchmark::DoNotOptimize(c);
  }
  state.counters["corrected_fraction"] = total ? double(corrected) / total : 0;
}
BENCHMARK(BM_CorrectPoint)->Unit(benchmark::kMicrosecond);

// Worst case of step 5: a model of exactly 6 trajectories interpolates their coefficients,
// so at each representative point all six level sets pass through the ε-window and all 15
// pairs are intersected in full.
void BM_CorrectPointAllPairs(benchmark::State& state) {
  const auto tracks = scene(6, 240);
  const EllipsoidModel model = EllipsoidModel::fit(tracks);
  std::vector<startrail::TrajectoryFit> fits;
  for (const auto& t : tracks) fits.push_back(startrail::fit_trajectory(t, model.fit_options()));
  std::size_t k = 0;
  int corrected = 0, total = 0, candidates = 0;
  for (auto _ : state) {
    const auto& f = fits[k++ % fits.size()];
    const auto c = model.correct_point(f.x_bar, f.y_bar, f.coefficients(), 2.0);
    corrected += c.status == startrail::CorrectionStatus::kCorrected;
    candidates += c.candidates;
    ++total;
    benchmark::DoNotOptimize(c);
  }
  state.counters["corrected_fraction"] = total ? double(corrected) / total : 0;
  state.counters["candidates"] = total ? double(candidates) / total : 0;
}
BENCHMARK(BM_CorrectPointAllPairs)->Unit(benchmark::kMicrosecond);

// Whole `correct` of a tracks set, per point: windowed κ_A (41 points) + step 5.
void BM_CorrectTracksWindowedPerPoint(benchmark::State& state) {
  const auto tracks = scene(10, 240);
  const EllipsoidModel model = EllipsoidModel::fit(tracks);
  startrail::EllipsoidCorrectOptions o;
  o.window = static_cast<int>(state.range(0));
  std::size_t points = 0;
  for (const auto& t : tracks) points += t.size();
  for (auto _ : state) benchmark::DoNotOptimize(model.correct(tracks, o));
  state.counters["per_point_us"] = benchmark::Counter(
      static_cast<double>(points) * 1e-6,
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_CorrectTracksWindowedPerPoint)->Arg(0)->Arg(41)->Unit(benchmark::kMillisecond);

// Steps 1–4: 26 trajectories, 120 samples each.
void BM_Fit26Trajectories120Samples(benchmark::State& state) {
  const auto tracks = scene(26, 200);
  startrail::EllipsoidFitOptions o;
  o.samples = 120;
  for (auto _ : state) benchmark::DoNotOptimize(EllipsoidModel::fit(tracks, o));
  state.counters["trajectories"] = static_cast<double>(tracks.size());
}
BENCHMARK(BM_Fit26Trajectories120Samples)->Unit(benchmark::kMicrosecond);

}  // namespace
