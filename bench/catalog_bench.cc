// Cone search on the magnitude-6 Stellarium catalog (the 10° query of the spec), plus
// variants. Skips (with an error message) if stellarium-data is not installed.
//   bench_catalog --benchmark_repetitions=5
#include <benchmark/benchmark.h>

#include <map>
#include <random>

#include "startrail/catalog/star_catalog.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace {

using startrail::StarCatalog;

const StarCatalog* catalog(double max_vmag) {
  static std::map<double, StarCatalog> cache;
  auto it = cache.find(max_vmag);
  if (it == cache.end()) {
    try {
      it = cache.emplace(max_vmag, StarCatalog::load_default(max_vmag, 2026.0)).first;
    } catch (const startrail::Error&) {
      return nullptr;
    }
  }
  return &it->second;
}

std::vector<Eigen::Vector3d> directions(std::size_t n) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> g;
  std::vector<Eigen::Vector3d> d(n);
  for (auto& v : d) v = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
  return d;
}

void cone(benchmark::State& state, double max_vmag, double radius_deg) {
  const StarCatalog* c = catalog(max_vmag);
  if (c == nullptr) {
    state.SkipWithError("stellarium-data not installed");
    return;
  }
  const auto dirs = directions(4096);
  std::vector<std::size_t> out;
  std::size_t k = 0, found = 0;
  for (auto _ : state) {
    c->cone_search(dirs[k++ & 4095], radius_deg * startrail::kDegToRad, max_vmag, out);
    found += out.size();
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["stars_per_query"] =
      benchmark::Counter(static_cast<double>(found) / static_cast<double>(state.iterations()));
  state.counters["catalog_size"] = static_cast<double>(c->size());
}

void BM_Cone10deg_Mag6(benchmark::State& s) { cone(s, 6.0, 10.0); }
void BM_Cone5deg_Mag6(benchmark::State& s) { cone(s, 6.0, 5.0); }
void BM_Cone10deg_Mag75(benchmark::State& s) { cone(s, 7.5, 10.0); }
void BM_Cone20deg_Mag65(benchmark::State& s) { cone(s, 6.5, 20.0); }

void BM_BruteForce10deg_Mag6(benchmark::State& state) {
  const StarCatalog* c = catalog(6.0);
  if (c == nullptr) {
    state.SkipWithError("stellarium-data not installed");
    return;
  }
  const auto dirs = directions(4096);
  const double cr = std::cos(10 * startrail::kDegToRad);
  std::vector<std::size_t> out;
  std::size_t k = 0;
  for (auto _ : state) {
    out.clear();
    const Eigen::Vector3d& d = dirs[k++ & 4095];
    for (std::size_t i = 0; i < c->size(); ++i)
      if ((*c)[i].unit.dot(d) >= cr) out.push_back(i);
    benchmark::DoNotOptimize(out.data());
  }
}

void BM_LoadDefault_Mag65(benchmark::State& state) {
  for (auto _ : state) {
    try {
      StarCatalog c = StarCatalog::load_default(6.5);
      benchmark::DoNotOptimize(c.size());
    } catch (const startrail::Error& e) {
      state.SkipWithError(e.what());
      return;
    }
  }
}

}  // namespace

BENCHMARK(BM_Cone10deg_Mag6);
BENCHMARK(BM_Cone5deg_Mag6);
BENCHMARK(BM_Cone10deg_Mag75);
BENCHMARK(BM_Cone20deg_Mag65);
BENCHMARK(BM_BruteForce10deg_Mag6);
BENCHMARK(BM_LoadDefault_Mag65)->Unit(benchmark::kMillisecond);
