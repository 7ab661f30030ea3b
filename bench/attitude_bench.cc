// Star identification and attitude speed.
//   build/bench/bench_attitude --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// - BM_Quest10 / BM_Davenport10: attitude from 10 weighted pairs (QUEST vs the q-method's
//   4×4 eigen solve, the baseline). Target QUEST ≤ 1 µs.
// - BM_LostInSpace20deg: identification + verification + refinement of random 20.1° frames
//   (paper camera, V < 6 stars, 1 px noise, 2 false stars), cycling over 64 attitudes.
//   Target ≤ 1 ms median.
// - BM_LostInSpaceSmearedPng: the same on the star points extracted from LOST's smeared
//   frame lost_1.png (skipped when ../shared/data/lost is absent).
// - BM_Tracking20deg: identification from a predicted attitude 30″ off. Target ≤ 50 µs.
// - BM_SolveImage1024 / BM_Extract1024: read + extract + identify of lost_0.png (1024²,
//   8-bit) in-process, next to extraction alone (the baseline).
// - BM_SolveDecoded1024 / BM_DecodePng1024: the same solve split in two: extract + identify
//   of the frame already in memory (what a sensor's frame buffer gives; target ≤ 5 ms), and
//   the PNG decoding alone (image/png_direct.h: libdeflate, RGB → grey), the larger part of
//   BM_SolveImage1024.
// - BM_SolveFits1024 / BM_SolvePgm1024 / BM_SolvePng16_1024: the same frame from a 16-bit
//   FITS file (what `startrail simulate` and most sensors' tools write), a 16-bit PGM, and a
//   16-bit grey PNG: read + extract + identify in-process, target ≤ 5 ms.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>

#include "startrail/attitude/estimation.h"
#include "startrail/attitude/identification_test_util.h"
#include "startrail/attitude/pattern_database.h"
#include "startrail/attitude/star_identifier.h"
#include "startrail/extract/extractor.h"
#include "startrail/image/image_io.h"

namespace {

using namespace startrail;

const PatternDatabase& db() {
  static const PatternDatabase d = [] {
    PatternDatabaseOptions o;
    o.fov_min_deg = o.fov_max_deg = CameraModel{}.fov_x_deg();
    o.max_vmag = 6.5;
    return PatternDatabase::build(StarCatalog::load_default(6.5), o);
  }();
  return d;
}

const std::vector<testing::SyntheticFrame>& frames() {
  static const auto f = [] {
    std::mt19937_64 rng(11);
    std::vector<testing::SyntheticFrame> out;
    for (int i = 0; i < 64; ++i)
      out.push_back(testing::synthetic_frame(db().catalog(), CameraModel{},
                                             testing::random_attitude(rng), i, {}, rng));
    return out;
  }();
  return f;
}

std::vector<DirectionPair> pairs10() {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0, 1);
  Eigen::Quaterniond q = testing::random_attitude(rng);
  std::vector<DirectionPair> p;
  for (int i = 0; i < 10; ++i) {
    DirectionPair d;
    d.sensor = Eigen::Vector3d(0.15 * g(rng), 0.15 * g(rng), 1).normalized();
    d.inertial = q.conjugate() * d.sensor;
    d.sensor = (d.sensor + Eigen::Vector3d(g(rng), g(rng), g(rng)) * 1e-5).normalized();
    d.sigma_rad = 1e-5 * (1 + 0.1 * i);
    p.push_back(d);
  }
  return p;
}

void BM_Quest10(benchmark::State& state) {
  auto p = pairs10();
  for (auto _ : state) benchmark::DoNotOptimize(quest(p.data(), p.size()));
}
BENCHMARK(BM_Quest10);

void BM_Davenport10(benchmark::State& state) {
  auto p = pairs10();
  for (auto _ : state) benchmark::DoNotOptimize(davenport_q(p));
}
BENCHMARK(BM_Davenport10);

// Lost-in-space over the 64 frames in turn, with the fraction solved.
void run_lost_in_space(benchmark::State& state, const SolveOptions& options) {
  StarIdentifier id(db(), CameraModel{}, options);
  std::size_t i = 0, solved = 0, n = 0;
  for (auto _ : state) {
    FrameSolution s = id.lost_in_space(frames()[i++ % frames().size()].points);
    solved += s.solved;
    ++n;
  }
  state.counters["solved_fraction"] = static_cast<double>(solved) / static_cast<double>(n);
}

void BM_LostInSpace20deg(benchmark::State& state) { run_lost_in_space(state, SolveOptions{}); }
BENCHMARK(BM_LostInSpace20deg)->Unit(benchmark::kMicrosecond);

// The same frames with the joint camera refinement asked for (solve's default): its cost
// over BM_LostInSpace20deg (the guards leave these ideal-camera frames at focal-only).
void BM_LostInSpace20degRefineCamera(benchmark::State& state) {
  SolveOptions o;
  o.camera_refinement.parameters = parse_camera_parameters("focal+center+k1");
  run_lost_in_space(state, o);
}
BENCHMARK(BM_LostInSpace20degRefineCamera)->Unit(benchmark::kMicrosecond);

// Step 7 (screening, star_identifier.h) off: the baseline of its cost.
SolveOptions unscreened() {
  SolveOptions o;
  o.unresolved_radius_px = 0;
  o.excluded_flags = 0;
  o.reject_sigma = 0;
  return o;
}
void BM_LostInSpace20degUnscreened(benchmark::State& state) {
  run_lost_in_space(state, unscreened());
}
BENCHMARK(BM_LostInSpace20degUnscreened)->Unit(benchmark::kMicrosecond);

void run_tracking(benchmark::State& state, const SolveOptions& options) {
  StarIdentifier id(db(), CameraModel{}, options);
  std::mt19937_64 rng(5);
  std::vector<Eigen::Quaterniond> pred;
  for (const auto& f : frames())
    pred.push_back(quaternion_from_rotation_vector(Eigen::Vector3d(1, -1, 2).normalized() * 30 *
                                                   kArcsecToRad) *
                   f.q);
  std::size_t i = 0, solved = 0, n = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % frames().size();
    FrameSolution s = id.track(frames()[k].points, pred[k]);
    solved += s.solved;
    ++n;
  }
  state.counters["solved_fraction"] = static_cast<double>(solved) / static_cast<double>(n);
}
void BM_Tracking20deg(benchmark::State& state) { run_tracking(state, SolveOptions{}); }
BENCHMARK(BM_Tracking20deg)->Unit(benchmark::kMicrosecond);
void BM_Tracking20degUnscreened(benchmark::State& state) { run_tracking(state, unscreened()); }
BENCHMARK(BM_Tracking20degUnscreened)->Unit(benchmark::kMicrosecond);

std::filesystem::path lost_png(int k) {
  return std::filesystem::path(STARTRAIL_SHARED_DIR) / "data" / "lost" /
         ("lost_" + std::to_string(k) + ".png");
}

// False (and the benchmark skipped, saying why) when ../shared/data/lost is absent.
bool have_lost_png(benchmark::State& state, int k) {
  if (std::filesystem::exists(lost_png(k))) return true;
  state.SkipWithError(("../shared/data/lost/lost_" + std::to_string(k) + ".png not found").c_str());
  return false;
}

CameraModel lost_camera() {
  CameraModel c;  // 20° horizontal field over 1024 px
  c.pixel_pitch_mm = 0.01;
  c.focal_length_mm = 512.0 / std::tan(10 * kDegToRad) * c.pixel_pitch_mm;
  return c;
}

void BM_LostInSpaceSmearedPng(benchmark::State& state) {
  if (!have_lost_png(state, 1)) return;
  auto pts = extract_star_points(read_image(lost_png(1))).points;
  StarIdentifier id(db(), lost_camera());
  bool solved = false;
  for (auto _ : state) solved = id.lost_in_space(pts).solved;
  state.counters["solved"] = solved;
  state.counters["points"] = static_cast<double>(pts.size());
}
BENCHMARK(BM_LostInSpaceSmearedPng)->Unit(benchmark::kMicrosecond);

void BM_Extract1024(benchmark::State& state) {
  if (!have_lost_png(state, 0)) return;
  for (auto _ : state) benchmark::DoNotOptimize(extract_star_points(read_image(lost_png(0))));
}
BENCHMARK(BM_Extract1024)->Unit(benchmark::kMillisecond);

void BM_SolveImage1024(benchmark::State& state) {
  if (!have_lost_png(state, 0)) return;
  StarIdentifier id(db(), lost_camera());
  bool solved = false;
  for (auto _ : state)
    solved = id.lost_in_space(extract_star_points(read_image(lost_png(0))).points).solved;
  state.counters["solved"] = solved;
}
BENCHMARK(BM_SolveImage1024)->Unit(benchmark::kMillisecond);

void BM_SolveDecoded1024(benchmark::State& state) {
  if (!have_lost_png(state, 0)) return;
  const Image image = read_image(lost_png(0));
  StarIdentifier id(db(), lost_camera());
  bool solved = false;
  for (auto _ : state) solved = id.lost_in_space(extract_star_points(image).points).solved;
  state.counters["solved"] = solved;
}
BENCHMARK(BM_SolveDecoded1024)->Unit(benchmark::kMillisecond);

// The frame written to a file of another format, then read + extract + identify.
enum class FrameFile { kFits, kPgm, kPng16 };

void write_frame_file(const std::filesystem::path& path, const Image& image, FrameFile format) {
  switch (format) {
    case FrameFile::kFits:
      write_fits_u16(path, image);
      return;
    case FrameFile::kPng16:
      write_png(path, image, 16);
      return;
    case FrameFile::kPgm: {  // binary PGM, 16-bit big-endian samples
      std::ofstream out(path, std::ios::binary);
      out << "P5\n" << image.width << ' ' << image.height << "\n65535\n";
      for (const float v : image.data) {
        const auto u = static_cast<std::uint16_t>(std::clamp(v, 0.0f, 65535.0f));
        const char be[2] = {static_cast<char>(u >> 8), static_cast<char>(u & 0xff)};
        out.write(be, 2);
      }
      return;
    }
  }
}

void solve_from_file(benchmark::State& state, FrameFile format, const char* extension) {
  if (!have_lost_png(state, 0)) return;
  const auto path = std::filesystem::temp_directory_path() /
                    ("startrail_bench_lost_0_" + std::to_string(::getpid()) + extension);
  write_frame_file(path, read_image(lost_png(0)), format);
  StarIdentifier id(db(), lost_camera());
  bool solved = false;
  for (auto _ : state)
    solved = id.lost_in_space(extract_star_points(read_image(path)).points).solved;
  std::filesystem::remove(path);
  state.counters["solved"] = solved;
}

void BM_SolveFits1024(benchmark::State& state) {
  solve_from_file(state, FrameFile::kFits, ".fits");
}
BENCHMARK(BM_SolveFits1024)->Unit(benchmark::kMillisecond);

void BM_SolvePgm1024(benchmark::State& state) { solve_from_file(state, FrameFile::kPgm, ".pgm"); }
BENCHMARK(BM_SolvePgm1024)->Unit(benchmark::kMillisecond);

// Our own 16-bit grey PNG (zlib level 6, libpng's adaptive filters).
void BM_SolvePng16_1024(benchmark::State& state) {
  solve_from_file(state, FrameFile::kPng16, ".png");
}
BENCHMARK(BM_SolvePng16_1024)->Unit(benchmark::kMillisecond);

void BM_DecodePng1024(benchmark::State& state) {
  if (!have_lost_png(state, 0)) return;
  for (auto _ : state) benchmark::DoNotOptimize(read_image(lost_png(0)));
}
BENCHMARK(BM_DecodePng1024)->Unit(benchmark::kMillisecond);

}  // namespace
