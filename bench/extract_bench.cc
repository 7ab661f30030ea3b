// Extraction speed on a 1024 × 1024 16-bit-like frame: 30 stars (σ = 1.2 px, 2000–60000 e⁻)
// on a 100 e⁻ sky with read noise 5 e⁻, values rounded to integers as a 16-bit file holds.
// Target: centre of gravity ≤ 3–4 ms median on one core, with the default matched filter
// (BM_ExtractCog) and without it (BM_ExtractCogNoFilter, raw-image threshold).
//   build/bench/bench_extract --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/core/random.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/overlay.h"
#include "startrail/extract/synthetic_test_frames.h"
#include "startrail/image/render_png.h"

namespace {

using namespace startrail;

Image make_frame(std::uint64_t seed) {
  Image im(1024, 1024);
  auto rng = make_rng(seed);
  std::uniform_real_distribution<double> pos(20, 1004), lf(std::log(2000.0), std::log(6e4));
  for (int i = 0; i < 30; ++i) synthetic::add_star(im, pos(rng), pos(rng), 1.2, std::exp(lf(rng)));
  synthetic::add_noise(im, rng, 100, 5);
  for (float& v : im.data) v = std::clamp(std::round(v), 0.0f, 65535.0f);
  return im;
}

const Image& frame() {
  static const Image img = make_frame(2024);
  return img;
}

void run_options(benchmark::State& state, const Image& img, const ExtractOptions& o) {
  std::size_t points = 0;
  for (auto _ : state) {
    ExtractResult r = extract_star_points(img, o);
    points = r.points.size();
    benchmark::DoNotOptimize(r.points.data());
  }
  state.counters["points"] = static_cast<double>(points);
}

void run(benchmark::State& state, CentroidMethod method,
         DetectionFilter filter = DetectionOptions{}.filter) {
  ExtractOptions o;
  o.method = method;
  o.detection.filter = filter;
  run_options(state, frame(), o);
}

void BM_ExtractCog(benchmark::State& s) { run(s, CentroidMethod::kCog); }

// The same kind of frame, but 2 or 8 different ones in turn (seeds 1–8), as a sequence gives:
// one frame extracted over and over lets the branch predictor learn its pixels and hides the
// cost of data-dependent branches (the background's sort: 0.41 -> 0.27 ms made BM_ExtractCog
// only 2 % faster, `extract` of 240 simulated frames 17 %); 8 frames (32 MB) also leave the
// caches, as a frame decoded just before its extraction does not.
void BM_ExtractCogFreshFrames(benchmark::State& state) {
  static const std::vector<Image> frames = [] {
    std::vector<Image> v;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) v.push_back(make_frame(seed));
    return v;
  }();
  const std::size_t n = static_cast<std::size_t>(state.range(0));
  std::size_t i = 0, points = 0;
  for (auto _ : state) {
    ExtractResult r = extract_star_points(frames[i++ % n]);
    points += r.points.size();
    benchmark::DoNotOptimize(r.points.data());
  }
  state.counters["points"] =
      benchmark::Counter(static_cast<double>(points), benchmark::Counter::kAvgIterations);
}
void BM_ExtractCogNoFilter(benchmark::State& s) {
  run(s, CentroidMethod::kCog, DetectionFilter::kNone);
}
void BM_ExtractIwcog(benchmark::State& s) { run(s, CentroidMethod::kIwcog); }

// The streak path (extract/streak_fragments.h) on and off: on the static frame above its gate
// must cost nothing (BM_ExtractCog vs BM_ExtractCogNoStreaks, same run); on a streaked frame
// (the same 30 stars as 10 px streaks at 30°, plus 30 faint ones) what the merging and the
// re-centring cost.
const Image& streaked_frame() {
  static const Image img = [] {
    Image im(1024, 1024);
    auto rng = make_rng(2024);
    std::uniform_real_distribution<double> pos(20, 1004), lf(std::log(2000.0), std::log(6e4));
    for (int i = 0; i < 30; ++i)
      synthetic::add_streak(im, pos(rng), pos(rng), 10, 0.52, 1.2, std::exp(lf(rng)));
    for (int i = 0; i < 30; ++i) synthetic::add_streak(im, pos(rng), pos(rng), 10, 0.52, 1.2, 900);
    synthetic::add_noise(im, rng, 100, 5);
    for (float& v : im.data) v = std::clamp(std::round(v), 0.0f, 65535.0f);
    return im;
  }();
  return img;
}
void run_streaks(benchmark::State& state, const Image& img, bool streaks) {
  ExtractOptions o;
  o.streaks.enabled = streaks;
  run_options(state, img, o);
}
// The streak path's gate alone on the static frame's components (what the static frame pays).
void BM_StreakGateStatic(benchmark::State& state) {
  const Image& img = frame();
  const DetectionResult det = detect_components(img, estimate_background(img));
  bool streaked = false;
  for (auto _ : state) {
    const StreakField f = measure_streak_field(img, det.components);
    streaked = f.streaked;
    benchmark::DoNotOptimize(f.mask_length);
  }
  state.counters["streaked"] = streaked;
  state.counters["components"] = static_cast<double>(det.components.size());
}
void BM_ExtractCogNoStreaks(benchmark::State& s) { run_streaks(s, frame(), false); }
void BM_ExtractCogStreaked(benchmark::State& s) { run_streaks(s, streaked_frame(), true); }
void BM_ExtractCogStreakedNoStreaks(benchmark::State& s) {
  run_streaks(s, streaked_frame(), false);
}
void BM_ExtractGauss(benchmark::State& s) { run(s, CentroidMethod::kGauss); }
void BM_ExtractStreak(benchmark::State& s) { run(s, CentroidMethod::kStreak); }

void BM_Background(benchmark::State& state) {
  const Image& img = frame();
  for (auto _ : state) {
    BackgroundMap m = estimate_background(img);
    benchmark::DoNotOptimize(m.level.data());
  }
}

// `extract --overlay` on the same frame and its points, to compare with BM_ExtractCog in the
// same run (target: BM_OverlayFrame ≤ BM_ExtractCog): the picture (render_extraction_overlay:
// display stretch, grey levels, rings), its PNG encoding, and both with the file written.
// BM_OverlayFrameRgbBaseline is the path before (RGB render_grey, rings, write_png_rgb:
// libpng + zlib level 1, Z_RLE, palette found by a scan of the RGB pixels).
const std::vector<StarPoint>& frame_points() {
  static const std::vector<StarPoint> pts = extract_star_points(frame()).points;
  return pts;
}

std::filesystem::path overlay_path(const char* name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("startrail_extract_bench_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

void BM_OverlayRender(benchmark::State& state) {
  IndexedImage pic;
  for (auto _ : state) {
    render_extraction_overlay(frame(), frame_points(), pic);
    benchmark::DoNotOptimize(pic.index.data());
  }
}

void BM_OverlayEncode(benchmark::State& state) {
  const IndexedImage pic = render_extraction_overlay(frame(), frame_points());
  std::size_t bytes = 0;
  for (auto _ : state) {
    std::vector<std::uint8_t> png = encode_png_indexed(pic);
    bytes = png.size();
    benchmark::DoNotOptimize(png.data());
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}

void BM_OverlayFrame(benchmark::State& state) {
  const auto path = overlay_path("overlay.png");
  IndexedImage pic;  // reused, as `extract --overlay` does per thread
  for (auto _ : state) {
    // A new file each time, as `extract --overlay` writes into a new folder: replacing a file
    // by rename makes ext4 start writing it back at once (auto_da_alloc), which the batch
    // does not pay.
    state.PauseTiming();
    std::filesystem::remove(path);
    state.ResumeTiming();
    render_extraction_overlay(frame(), frame_points(), pic);
    write_png_indexed(path, pic);
  }
  state.counters["bytes"] = static_cast<double>(std::filesystem::file_size(path));
}

void BM_OverlayFrameRgbBaseline(benchmark::State& state) {
  const auto path = overlay_path("overlay_rgb.png");
  for (auto _ : state) {
    state.PauseTiming();
    std::filesystem::remove(path);
    state.ResumeTiming();
    RgbImage rgb = render_grey(frame());
    for (const auto& p : frame_points()) {
      const double r = std::max(4.0, 2.0 * std::sqrt(p.pixels / M_PI) + 2.0);
      draw_circle(rgb, p.x, p.y, r, kGreen);
      draw_circle(rgb, p.x, p.y, r + 1.0, kGreen);
    }
    write_png_rgb(path, rgb);
  }
  state.counters["bytes"] = static_cast<double>(std::filesystem::file_size(path));
}

BENCHMARK(BM_Background)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OverlayRender)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OverlayEncode)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OverlayFrame)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_OverlayFrameRgbBaseline)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExtractCog)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExtractCogFreshFrames)->Arg(2)->Arg(8)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExtractCogNoFilter)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExtractCogNoStreaks)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StreakGateStatic)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ExtractCogStreaked)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExtractCogStreakedNoStreaks)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExtractIwcog)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExtractGauss)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ExtractStreak)->Unit(benchmark::kMillisecond);

}  // namespace
