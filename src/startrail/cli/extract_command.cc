// `startrail extract`: star points (centroids) from frames.
//   startrail extract DIR_OR_FILES... --out points.csv [--method cog|iwcog|gauss|streak] ...
// Frame times (resolve_frame_time, image/frame_times.h): explicit user input wins — the
// --times CSV (file,time_s; a frame it does not list is an error), then --frame-rate — then
// the file's TIME_S header card, else the frame index (with a warning). Frames are numbered
// 0.. in input order (a directory's image files sorted by name).
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "startrail/cli/commands.h"
#include "startrail/cli/option_checks.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/core/progress.h"
#include "startrail/core/star_point.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/frame_sequence.h"
#include "startrail/extract/overlay.h"
#include "startrail/image/frame_times.h"
#include "startrail/image/image_io.h"
#include "startrail/image/render_png.h"

namespace startrail::cli {
namespace {

namespace fs = std::filesystem;

struct ExtractArgs {
  std::vector<std::string> inputs;
  std::string out;
  std::string method = "cog";
  std::string filter = std::string(detection_filter_name(DetectionOptions{}.filter));
  double filter_sigma = DetectionOptions{}.filter_sigma;
  double sigma_k = 5.0;
  int min_pixels = 3;
  bool split_blends = BlendSplitOptions{}.enabled;
  bool streaks = StreakFragmentOptions{}.enabled;
  unsigned threads = 0;
  double frame_rate_hz = 0;
  std::string times_csv;
  std::string overlay_dir;
  bool skip_bad = false;
  int tile = 64;
  double psf_sigma = 0;
  double gain = 0;
  double saturation = NAN;
  bool quiet = false;
  bool force = false;
};

bool is_image_name(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  static const char* const kExt[] = {".fits", ".fit",  ".fts", ".png", ".tif", ".tiff",
                                     ".jpg",  ".jpeg", ".pgm", ".pnm", ".ppm"};
  for (const char* e : kExt)
    if (ext == e) return true;
  return false;
}

std::vector<fs::path> expand_inputs(const std::vector<std::string>& inputs) {
  std::vector<fs::path> files;
  for (const auto& in : inputs) {
    const fs::path p(in);
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> dir;
      for (const auto& e : fs::directory_iterator(p))
        if (e.is_regular_file() && is_image_name(e.path())) dir.push_back(e.path());
      if (dir.empty())
        throw Error(fmt::format(
            "input folder '{}' holds no image files (.fits/.fit/.fts/.png/.tif/.tiff/.jpg/"
            ".jpeg/.pgm/.pnm/.ppm)",
            in));
      std::sort(dir.begin(), dir.end(),
                [](const fs::path& a, const fs::path& b) { return a.filename() < b.filename(); });
      files.insert(files.end(), dir.begin(), dir.end());
    } else if (fs::exists(p, ec)) {
      files.push_back(p);
    } else {
      throw Error(fmt::format("input '{}' does not exist", in));
    }
  }
  return files;
}

void write_overlay(const fs::path& path, const Image& image, const std::vector<StarPoint>& pts) {
  thread_local IndexedImage picture;  // one per worker thread, reused frame after frame
  render_extraction_overlay(image, pts, picture);
  write_png_indexed(path, picture);
}

void run_extract(const ExtractArgs& a) {
  const auto method = parse_centroid_method(a.method);
  if (!method)
    throw Error(fmt::format("--method: unknown centroid method '{}' (expected {})", a.method,
                            centroid_method_names()));
  const auto filter = parse_detection_filter(a.filter);
  if (!filter)
    throw Error(fmt::format("--filter: unknown detection filter '{}' (expected {})", a.filter,
                            detection_filter_names()));
  if (a.out.empty()) throw Error("--out is required");
  if (a.frame_rate_hz < 0 || !std::isfinite(a.frame_rate_hz))
    throw Error(fmt::format("--frame-rate must be > 0, got {}", a.frame_rate_hz));
  const std::vector<fs::path> files = expand_inputs(a.inputs);
  FrameTimeSources time_sources;
  if (!a.times_csv.empty()) {
    time_sources.csv_times = read_frame_times(a.times_csv);
    // Frames are numbered in input order: their --times must increase in that order (checked
    // here, before the work, so the message names the CSV rather than a later track failure).
    std::optional<double> prev;
    std::size_t prev_i = 0;
    for (std::size_t i = 0; i < files.size(); ++i) {
      const std::optional<double> t = lookup_frame_time(*time_sources.csv_times, files[i]);
      if (!t) continue;  // reported by resolve_frame_time
      if (prev && !(*t > *prev))
        throw Error(fmt::format(
            "--times {}: frame {} ('{}') at {} s is not after frame {} ('{}') at {} s; frame "
            "times must increase in input order (a folder's files are sorted by name)",
            a.times_csv, i, files[i].filename().string(), *t, prev_i,
            files[prev_i].filename().string(), *prev));
      prev = t;
      prev_i = i;
    }
  }
  if (a.frame_rate_hz > 0) time_sources.rate_hz = a.frame_rate_hz;

  ExtractOptions opt;
  opt.method = *method;
  opt.detection.filter = *filter;
  opt.detection.filter_sigma = a.filter_sigma;
  opt.detection.sigma_k = a.sigma_k;
  opt.detection.min_pixels = a.min_pixels;
  opt.background.tile_size = a.tile;
  opt.centroid.psf_sigma = a.psf_sigma;
  opt.centroid.gain = a.gain;
  opt.saturation = a.saturation;
  opt.split.enabled = a.split_blends;
  opt.streaks.enabled = a.streaks;

  // Every output checked and staged before any frame is read (core/output_plan.h).
  OutputPlan plan;
  for (const auto& in : a.inputs) plan.add_input(in);
  for (const auto& f : files) plan.add_input(f);
  plan.add_input(a.times_csv);
  const fs::path out_path = plan.add_file("--out", a.out, /*allow_stdout=*/true);
  fs::path overlay;
  if (!a.overlay_dir.empty()) overlay = plan.add_folder("--overlay", a.overlay_dir, a.force);

  ProgressBar bar("extract", files.size(), progress_options(!a.quiet && files.size() > 1));
  FrameCallback draw_overlay = [&](std::size_t i, const Image& image,
                                   const std::vector<StarPoint>& pts) {
    if (!overlay.empty()) write_overlay(overlay / fmt::format("frame_{:05d}.png", i), image, pts);
    bar.advance();
  };
  const std::vector<FrameOutcome> frames =
      extract_frame_sequence(files, opt, time_sources, a.threads, draw_overlay);
  bar.finish();

  // Bad files: abort on the first (in input order) unless --skip-bad.
  int skipped = 0;
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (!frames[i].ok) {
      if (!a.skip_bad)
        throw Error(fmt::format("frame {} ({}): {} (use --skip-bad to skip bad files)", i,
                                files[i].string(), frames[i].error));
      std::fprintf(stderr, "startrail extract: warning: skipping frame %zu: %s\n", i,
                   frames[i].error.c_str());
      ++skipped;
    }
  const FrameOutcome* first = nullptr;
  std::size_t first_index = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].ok) continue;
    if (!first) {
      first = &frames[i];
      first_index = i;
    } else if (frames[i].width != first->width || frames[i].height != first->height) {
      throw Error(
          fmt::format("frame {} ({}) is {}x{}, but frame {} ({}) is {}x{}: all frames "
                      "must have the same size",
                      i, files[i].string(), frames[i].width, frames[i].height, first_index,
                      files[first_index].string(), first->width, first->height));
    }
  }
  if (!first) throw Error("no frame could be read");

  // Times from the files' TIME_S cards must increase too.
  const FrameOutcome* prev = nullptr;
  std::size_t prev_i = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!frames[i].ok) continue;
    if (prev && !(frames[i].time_s > prev->time_s))
      throw Error(fmt::format(
          "frame {} ('{}') at {} s is not after frame {} ('{}') at {} s; frame times must "
          "increase in input order (give --times or --frame-rate to override the files' times)",
          i, files[i].string(), frames[i].time_s, prev_i, files[prev_i].string(), prev->time_s));
    prev = &frames[i];
    prev_i = i;
  }
  std::vector<StarPoint> points;
  bool index_times = false;
  double total_ms = 0;
  int used = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const FrameOutcome& f = frames[i];
    if (!f.ok) continue;
    ++used;
    total_ms += f.result.diagnostics.elapsed_ms;
    if (f.index_time) index_times = true;
    const ExtractDiagnostics& d = f.result.diagnostics;
    if (d.empty_image)
      std::fprintf(stderr, "startrail extract: warning: frame %zu (%s) is empty\n", i,
                   files[i].string().c_str());
    else if (d.saturated_fraction > 0.5)
      std::fprintf(stderr,
                   "startrail extract: warning: frame %zu (%s): %.0f%% of the pixels are "
                   "saturated\n",
                   i, files[i].string().c_str(), 100 * d.saturated_fraction);
    if (f.result.points.empty() && !d.empty_image)
      std::fprintf(stderr, "startrail extract: warning: frame %zu (%s): no star points found\n", i,
                   files[i].string().c_str());
    points.insert(points.end(), f.result.points.begin(), f.result.points.end());
  }
  if (index_times)
    std::fprintf(
        stderr,
        "startrail extract: warning: some frames have no time (no --times, no --frame-rate, "
        "no TIME_S card): their time_s is the frame index\n");
  write_star_points(out_path, points);
  plan.commit();
  if (!a.quiet)
    std::fprintf(
        a.out == "-" ? stderr : stdout,
        "extract: %d frame(s)%s, %zu star point(s), method %s, filter %s, k = %g, %.2f ms/frame "
        "(extraction only) -> %s\n",
        used, skipped ? fmt::format(" ({} skipped)", skipped).c_str() : "", points.size(),
        std::string(centroid_method_name(*method)).c_str(),
        std::string(detection_filter_name(*filter)).c_str(), a.sigma_k,
        used ? total_ms / used : 0.0, a.out.c_str());
}

}  // namespace

void add_extract_command(CLI::App& app) {
  auto args = std::make_shared<ExtractArgs>();
  auto* cmd = app.add_subcommand(
      "extract",
      "Extract star points (centroids) from frames: background and noise from sigma-clipped "
      "tiles, matched filter (or none) and threshold at k sigma, 8-connected components, hot-pixel "
      "rejection, then the "
      "chosen centroid method. Writes a CSV: frame,time_s,x,y,flux,peak,pixels,sigma_xy,flags,"
      "streak_length,streak_angle_deg,hip (pixels: x right, y down, (0,0) = centre of the "
      "top-left pixel; flags: 1 saturated, 2 edge, 4 blended, 8 streak fit or centred along "
      "the frame's streaks, 16 fit failed, 32 split from a close pair, 64 fragments of one streak "
      "merged, 128 on a rough background: local background sigma > 3x the frame's median, e.g. "
      "a lit foreground).");
  cmd->add_option("inputs", args->inputs,
                  "Image files (FITS, PNG, TIFF, JPEG, PGM) or folders (their image files, "
                  "sorted by name); frames are numbered in this order from 0")
      ->required();
  cmd->add_option("--out", args->out,
                  "Output star point CSV (written atomically; - = standard output)")
      ->required();
  cmd->add_option("--method", args->method,
                  "Centroid method: cog (centre of gravity), iwcog (iteratively weighted CoG), "
                  "gauss (2-D Gaussian fit), streak (smeared-star streak fit)")
      ->capture_default_str();
  cmd->add_option("--filter", args->filter,
                  "Detection filter: psf (matched filter: threshold the image convolved with a "
                  "Gaussian PSF of --filter-sigma at k times its noise; finds stars of peak SNR "
                  "4-5 that none misses) or none (threshold the raw image)")
      ->capture_default_str();
  cmd->add_option("--filter-sigma", args->filter_sigma,
                  "PSF sigma of the matched filter's kernel, pixels (--filter psf)")
      ->capture_default_str()
      ->check(in_range(0.1, 50, "px"));
  cmd->add_option("--sigma", args->sigma_k,
                  "Detection threshold k: k * noise sigma of the thresholded image (raw "
                  "background sigma for --filter none, the filtered image's sigma for psf)")
      ->capture_default_str()
      ->check(above(0, 1000));
  cmd->add_option("--min-pixels", args->min_pixels,
                  "Smallest component kept, pixels (smaller: noise, single-pixel events)")
      ->capture_default_str()
      ->check(whole_in_range(1, 1000000, "px"));
  cmd->add_option("--split-blends", args->split_blends,
                  "Split close pairs merged into one component into two star points when a "
                  "two-PSF fit beats one PSF (and a streak) by the detection threshold "
                  "(flag 32; never with --method streak): true|false")
      ->capture_default_str();
  cmd->add_option("--streaks", args->streaks,
                  "In frames whose bright stars are streaks (a slew): merge the fragments of one "
                  "streak into one point, centre the pieces along their streak (flags 8, 64) and "
                  "re-test the blend flag along it; "
                  "frames of round stars are untouched: true|false")
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, "Frames processed in parallel (0 = all cores)")
      ->capture_default_str()
      ->check(whole_in_range(0, 1024));
  cmd->add_option("--frame-rate", args->frame_rate_hz,
                  "Frame rate, Hz: frame i at i / rate s, overriding TIME_S header cards "
                  "(--times wins over it); 0 = none")
      ->capture_default_str()
      ->check(in_range(0, 1e6, "Hz"));
  cmd->add_option("--times", args->times_csv,
                  "Frame time CSV with columns file,time_s (s); overrides --frame-rate and "
                  "TIME_S header cards; every input must be listed")
      ->capture_default_str();
  cmd->add_option(
         "--overlay", args->overlay_dir,
         "Folder for one PNG per frame with the points circled (green; yellow "
         "saturated, magenta blended, cyan line = fitted streak); replaced as a whole at the end, "
         "only if it is empty or startrail wrote it (else --force)")
      ->capture_default_str();
  cmd->add_flag("--skip-bad", args->skip_bad,
                "Warn about and skip unreadable files instead of aborting");
  cmd->add_option("--tile", args->tile, "Background tile size, pixels")
      ->capture_default_str()
      ->check(whole_in_range(4, 65536, "px"));
  cmd->add_option("--psf-sigma", args->psf_sigma,
                  "Known PSF sigma, pixels, for iwcog/gauss/streak (0 = estimate per star)")
      ->capture_default_str()
      ->check(in_range(0, 50, "px"));
  cmd->add_option("--gain", args->gain,
                  "Gain, e-/ADU, for photon-noise weights and uncertainties (0 = background "
                  "noise only)")
      ->capture_default_str()
      ->check(in_range(0, 10000, "e-/ADU"));
  cmd->add_option("--saturation", args->saturation,
                  "Saturation level, ADU (default: from the file: its type's maximum or "
                  "SATURATE card)")
      ->check(above(0, 1e30, "ADU"));
  cmd->add_flag("--quiet", args->quiet, "No summary line on stdout");
  cmd->add_flag("--force", args->force,
                "Let --overlay replace an existing non-empty folder that startrail did not "
                "write (its files are deleted)");
  cmd->callback([args] { run_extract(*args); });
}

}  // namespace startrail::cli
