// Tracking speed: 1,000 frames of ~30 stars (synthetic rotating field, 0.2 px noise, 5 %
// missed, 2 false points per frame). Target: <= 50 ms per run (median).
#include <benchmark/benchmark.h>

#include "startrail/track/assignment.h"
#include "startrail/track/synthetic_field.h"
#include "startrail/track/tracker.h"

namespace {

void BM_Track1000Frames30Stars(benchmark::State& state) {
  startrail::SyntheticFieldOptions so;
  so.frames = 1000;
  so.step_px = 0.6;  // keep ~30 stars in the field over the run with stars coming and going
  so.seed = 11;
  const auto points = startrail::make_synthetic_field(so);
  std::size_t trajectories = 0;
  for (auto _ : state) {
    auto r = startrail::track_star_points(points);
    trajectories = r.trajectories.size();
    benchmark::DoNotOptimize(r);
  }
  state.counters["points"] = static_cast<double>(points.size());
  state.counters["trajectories"] = static_cast<double>(trajectories);
  state.counters["points_per_s"] = benchmark::Counter(
      static_cast<double>(points.size()), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Track1000Frames30Stars)->Unit(benchmark::kMillisecond);

void BM_Hungarian(benchmark::State& state) {
  const auto n = static_cast<Eigen::Index>(state.range(0));
  Eigen::MatrixXd c(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      c(i, j) = static_cast<double>((i * 7919 + j * 104729) % 1000) / 1000.0;
  for (auto _ : state) benchmark::DoNotOptimize(startrail::solve_assignment(c, 2.0));
}
BENCHMARK(BM_Hungarian)->Arg(10)->Arg(30)->Arg(100)->Unit(benchmark::kMicrosecond);

}  // namespace
