// Extraction on the frames another star tracker (LOST) rendered, next to LOST's own figures:
// ../shared/data/lost/lost_N.png (1024² 8-bit RGB, see that folder's README.md). Per frame:
// decoding the PNG, and extraction with the default options (matched filter, CoG), with
//   found        star points startrail returns
//   truth_hit    truth stars (lost_N.truth-centroids.txt, shifted by -0.5 px to startrail's
//                convention) with a startrail point within 2 px
//   lost_found   LOST's own centre-of-gravity points (lost_N.lost-cog-centroids.txt)
//   lost_hit     truth stars with a LOST point within 2 px
//   lost_only    truth stars LOST finds (within 2 px) that startrail does not
//   false        startrail points with no truth star within 2 px
//   split        components split into two points (blend splitting, mode 2)
//   peer_ms      LOST's extraction time on the frame (the README: median of its 5 runs' range)
// Modes (third argument): 0 = as before small-component rescue and blend splitting
// (small_component_sigma = 0, split off), 1 = the defaults, 2 = the defaults + blend splitting.
// The benchmarks are skipped (with a message) when the folder is absent.
//   build/bench/bench_lost --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <libdeflate.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#ifdef STARTRAIL_HAVE_SPNG
#include <spng.h>
#endif

#include "startrail/extract/extractor.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"

namespace {
namespace fs = std::filesystem;
using namespace startrail;

const fs::path kDir = fs::path(STARTRAIL_SHARED_DIR) / "data" / "lost";

struct Point {
  double x, y;
};

// "PREFIX_K_x value" / "PREFIX_K_y value" lines, in startrail's convention (-0.5 px).
std::vector<Point> read_centroids(const fs::path& file) {
  std::ifstream in(file);
  std::map<int, Point> by_index;
  std::string key;
  double value;
  while (in >> key >> value) {
    const auto last = key.rfind('_');
    if (last == std::string::npos || last == 0) continue;
    const std::string axis = key.substr(last + 1);
    if (axis != "x" && axis != "y") continue;
    const auto prev = key.rfind('_', last - 1);
    if (prev == std::string::npos) continue;
    const int k = std::stoi(key.substr(prev + 1, last - prev - 1));
    (axis == "x" ? by_index[k].x : by_index[k].y) = value - 0.5;
  }
  std::vector<Point> v;
  for (const auto& [k, p] : by_index) v.push_back(p);
  return v;
}

template <class Points>
bool has_near(const Points& pts, double x, double y, double reach) {
  for (const auto& p : pts)
    if (std::hypot(p.x - x, p.y - y) <= reach) return true;
  return false;
}

// LOST's extraction time per frame (README: the middle of its 5 runs' range), ms.
constexpr double kPeerMs[3] = {1.50, 1.365, 1.565};

fs::path frame_file(int n) { return kDir / ("lost_" + std::to_string(n) + ".png"); }

bool skip_if_absent(benchmark::State& state, int n) {
  if (fs::exists(frame_file(n))) return false;
  state.SkipWithError(("no " + frame_file(n).string() + " (the peer's frames): skipped").c_str());
  return true;
}

// What `startrail` does: the file read, then the direct decoder (image/png_direct.h,
// libdeflate) for this common layout.
void BM_LostDecodePng(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  if (skip_if_absent(state, n)) return;
  for (auto _ : state) benchmark::DoNotOptimize(read_image(frame_file(n)).data.data());
}

// The floor under BM_LostDecodePng: libdeflate's inflate of the frame's zlib stream alone
// (its IDAT chunks joined once, outside the loop), into a buffer of the exact size; no
// unfiltering, no conversion. What is left of BM_LostDecodePng is ours.
void BM_LostInflateOnly(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  if (skip_if_absent(state, n)) return;
  const std::vector<std::uint8_t> file = detail::read_file_bytes(frame_file(n));
  std::vector<std::uint8_t> stream;
  std::uint32_t width = 0, height = 0, bytes_per_pixel = 0;
  auto be32 = [&](std::size_t at) {
    return (std::uint32_t{file[at]} << 24) | (std::uint32_t{file[at + 1]} << 16) |
           (std::uint32_t{file[at + 2]} << 8) | std::uint32_t{file[at + 3]};
  };
  for (std::size_t at = 8; at + 12 <= file.size();) {
    const std::uint32_t len = be32(at);
    const std::string type(file.begin() + static_cast<std::ptrdiff_t>(at + 4),
                           file.begin() + static_cast<std::ptrdiff_t>(at + 8));
    if (type == "IHDR") {
      width = be32(at + 8);
      height = be32(at + 12);
      const int channels[] = {1, 0, 3, 0, 2, 0, 4};
      bytes_per_pixel = static_cast<std::uint32_t>(channels[file[at + 17]] * file[at + 16] / 8);
    }
    if (type == "IDAT")
      stream.insert(stream.end(), file.begin() + static_cast<std::ptrdiff_t>(at + 8),
                    file.begin() + static_cast<std::ptrdiff_t>(at + 8 + len));
    at += std::size_t{len} + 12;
  }
  std::vector<std::uint8_t> out(std::size_t{height} * (std::size_t{width} * bytes_per_pixel + 1));
  libdeflate_decompressor* d = libdeflate_alloc_decompressor();
  for (auto _ : state) {
    if (libdeflate_zlib_decompress(d, stream.data(), stream.size(), out.data(), out.size(),
                                   nullptr) != LIBDEFLATE_SUCCESS) {
      state.SkipWithError("libdeflate could not inflate the frame");
      break;
    }
    benchmark::DoNotOptimize(out.data());
  }
  libdeflate_free_decompressor(d);
  state.counters["MB_out"] = static_cast<double>(out.size()) / 1e6;
}
BENCHMARK(BM_LostInflateOnly)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

// The baseline in the same run: the same file through libpng (zlib's inflate).
void BM_LostDecodeLibpng(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  if (skip_if_absent(state, n)) return;
  for (auto _ : state) {
    const auto bytes = detail::read_file_bytes(frame_file(n));
    benchmark::DoNotOptimize(detail::read_png_libpng(frame_file(n), bytes).data.data());
  }
}
BENCHMARK(BM_LostDecodeLibpng)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

#ifdef STARTRAIL_HAVE_SPNG
// The same frame decoded with libspng (Debian libspng-dev) instead of libpng, to the same
// grey float Image (BT.601 luma of the 8-bit RGB samples, as read_image computes it), the
// file read once outside the loop (BM_LostDecodePng, read_image with libpng, reads it each
// time: ~1 % of its time).
void BM_LostDecodeSpng(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  if (skip_if_absent(state, n)) return;
  std::ifstream in(frame_file(n), std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  std::vector<unsigned char> rgb;
  for (auto _ : state) {
    spng_ctx* ctx = spng_ctx_new(0);
    spng_set_png_buffer(ctx, bytes.data(), bytes.size());
    spng_ihdr ihdr{};
    std::size_t size = 0;
    if (spng_get_ihdr(ctx, &ihdr) || spng_decoded_image_size(ctx, SPNG_FMT_RGB8, &size)) {
      state.SkipWithError("libspng cannot decode the frame");
      spng_ctx_free(ctx);
      return;
    }
    rgb.resize(size);
    spng_decode_image(ctx, rgb.data(), size, SPNG_FMT_RGB8, 0);
    spng_ctx_free(ctx);
    Image img(static_cast<int>(ihdr.width), static_cast<int>(ihdr.height));
    for (std::size_t i = 0; i < img.data.size(); ++i)
      img.data[i] = 0.299f * rgb[3 * i] + 0.587f * rgb[3 * i + 1] + 0.114f * rgb[3 * i + 2];
    benchmark::DoNotOptimize(img.data.data());
  }
}
BENCHMARK(BM_LostDecodeSpng)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
#endif

void BM_LostExtract(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  if (skip_if_absent(state, n)) return;
  const Image img = read_image(frame_file(n));
  const std::string stem = "lost_" + std::to_string(n);
  const std::vector<Point> truth = read_centroids(kDir / (stem + ".truth-centroids.txt"));
  const std::vector<Point> lost = read_centroids(kDir / (stem + ".lost-cog-centroids.txt"));
  ExtractOptions o;
  o.detection.filter = state.range(1) ? DetectionFilter::kPsf : DetectionFilter::kNone;
  const int mode = static_cast<int>(state.range(2));
  if (mode == 0) o.detection.small_component_sigma = 0;
  o.split.enabled = mode == 2;
  ExtractResult r;
  for (auto _ : state) {
    r = extract_star_points(img, o);
    benchmark::DoNotOptimize(r.points.data());
  }
  int truth_hit = 0, lost_hit = 0, lost_only = 0;
  for (const Point& t : truth) {
    const bool ours = has_near(r.points, t.x, t.y, 2.0);
    const bool theirs = has_near(lost, t.x, t.y, 2.0);
    truth_hit += ours;
    lost_hit += theirs;
    lost_only += theirs && !ours;
  }
  int false_points = 0;
  for (const StarPoint& p : r.points) false_points += !has_near(truth, p.x, p.y, 2.0);
  state.counters["false"] = false_points;
  state.counters["split"] = r.diagnostics.split;
  state.counters["found"] = static_cast<double>(r.points.size());
  state.counters["truth"] = static_cast<double>(truth.size());
  state.counters["truth_hit"] = truth_hit;
  state.counters["lost_found"] = static_cast<double>(lost.size());
  state.counters["lost_hit"] = lost_hit;
  state.counters["lost_only"] = lost_only;
  state.counters["peer_ms"] = kPeerMs[n];
}

}  // namespace

// Args: frame, matched filter (1) or none (0), mode (see above). The modes of one frame run
// one after the other, so their ratio is measured under the same load.
BENCHMARK(BM_LostDecodePng)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LostExtract)
    ->ArgsProduct({{0, 1, 2}, {1}, {0, 1, 2}})
    ->ArgsProduct({{0, 1, 2}, {0}, {0}})
    ->ArgNames({"frame", "psf", "mode"})
    ->Unit(benchmark::kMillisecond);
