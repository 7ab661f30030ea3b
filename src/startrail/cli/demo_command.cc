// `startrail demo`: the whole pipeline so far on the built-in default scenario (the paper's
// star sensor): simulate frames with truth → extract star points → track trajectories →
// evaluate both against the truth, with a star-trail picture and a Markdown report.
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "startrail/cli/commands.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/star_point.h"
#include "startrail/evaluate/point_matching.h"
#include "startrail/evaluate/track_labels.h"
#include "startrail/evaluate/truth.h"
#include "startrail/extract/frame_sequence.h"
#include "startrail/image/image_io.h"
#include "startrail/image/render_png.h"
#include "startrail/report/report_builder.h"
#include "startrail/simulate/dataset_writer.h"
#include "startrail/simulate/frame_renderer.h"
#include "startrail/simulate/scenario.h"
#include "startrail/track/star_trail.h"
#include "startrail/track/track_metrics.h"
#include "startrail/track/tracker.h"

namespace startrail::cli {
namespace {

struct DemoArgs {
  std::string out = "startrail-demo";
  std::string preset = "paper";
  int frames = 120;
  std::uint64_t seed = 1;
  unsigned threads = 0;
  std::string method = "cog";
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void run_demo(const DemoArgs& a) {
  auto method = parse_centroid_method(a.method);
  if (!method) {
    throw Error(
        fmt::format("unknown centroid method '{}'; valid: {}", a.method, centroid_method_names()));
  }
  if (a.frames < 2) throw Error("--frames must be at least 2");
  ScenarioConfig config = scenario_preset(a.preset);
  config.imaging.frames = a.frames;
  config.seed = a.seed;

  AtomicDirectory out(a.out);
  const auto sim_dir = out.file("simulated");

  // 1. Simulate.
  auto t0 = std::chrono::steady_clock::now();
  FrameRenderer renderer = FrameRenderer::create(config);
  DatasetOptions dopt;
  dopt.threads = a.threads;
  DatasetSummary sim = write_dataset(renderer, sim_dir, dopt);
  double t_sim = seconds_since(t0);

  // 2. Extract star points from every frame, in parallel; frame index = file order.
  t0 = std::chrono::steady_clock::now();
  std::vector<std::filesystem::path> frames = list_image_files(sim_dir);
  ExtractOptions eopt;
  eopt.method = *method;
  std::vector<StarPoint> points;
  for (const FrameOutcome& f : extract_frame_sequence(frames, eopt, {}, a.threads)) {
    if (!f.ok) throw Error(f.error);
    points.insert(points.end(), f.result.points.begin(), f.result.points.end());
  }
  write_star_points(out.file("points.csv"), points);
  double t_extract = seconds_since(t0);

  // 3. Track.
  t0 = std::chrono::steady_clock::now();
  TrackResult tracks = track_star_points(points);
  write_trajectories(out.file("tracks.csv"), tracks.trajectories);
  double t_track = seconds_since(t0);
  Image stack = max_stack(frames);
  write_png_rgb(out.file("trail.png"), render_star_trail(tracks.trajectories, {}, &stack));

  // 4. Evaluate against the truth.
  std::vector<TruthStar> truth = read_truth_stars(sim_dir / "truth_stars.csv");
  PointMatchOptions mopt;
  mopt.image_width = config.camera.width;
  mopt.image_height = config.camera.height;
  PointMatchReport match = match_points_to_truth(points, truth, mopt);

  // Tracking is scored against the extracted points (extraction misses are the extract
  // row's business): every matched point should end up in its star's trajectory.
  TrackScore tm = score_tracks(label_trajectories(tracks.trajectories, truth, mopt),
                               label_points(points, truth, match), 5);

  std::string report = fmt::format(
      "# startrail demo: preset '{}', {} frames, seed {}\n\n"
      "| stage | result |\n|---|---|\n"
      "| simulate | {} frames, {:.1f} stars/frame ({}–{}), rate {:.4f} °/s, smear {:.2f} px "
      "mean, {:.2f} s |\n"
      "| extract ({}) | {} points, completeness {:.4f}, false {:.2f}/frame, centroid RMS "
      "{:.4f} px vs exposure-averaged truth ({:.4f} px vs mid-exposure), {:.2f} s |\n"
      "| track | {} trajectories, mean length {:.1f}, purity {:.4f}, completeness {:.4f}, "
      "{} of {} stars fragmented, {:.3f} s |\n\n"
      "## Centroids against truth\n\n```\n{}```\n",
      a.preset, a.frames, a.seed, sim.frames, sim.stars_mean, sim.stars_min, sim.stars_max,
      sim.rate_deg_s_mean, sim.smear_px_mean, t_sim, a.method, points.size(), match.completeness(),
      match.false_per_frame(), match.rms_avg_px, match.rms_mid_px, t_extract,
      tracks.trajectories.size(), tracks.stats.mean_length, tm.purity, tm.completeness,
      tm.fragmented_stars, tm.eligible_stars, t_track, match.to_text());
  nlohmann::json metrics = {
      {"format", "startrail.demo-metrics"},
      {"version", 1},
      {"preset", a.preset},
      {"frames", a.frames},
      {"seed", a.seed},
      {"method", a.method},
      {"stars_per_frame_mean", sim.stars_mean},
      {"rate_deg_s_mean", sim.rate_deg_s_mean},
      {"smear_px_mean", sim.smear_px_mean},
      {"points", points.size()},
      {"truth_stars", match.truth_stars},
      {"detection_completeness", match.completeness()},
      {"false_detections_per_frame", match.false_per_frame()},
      {"centroid_rms_px", match.rms_avg_px},
      {"centroid_rms_mid_px", match.rms_mid_px},
      {"trajectories", tracks.trajectories.size()},
      {"tracking_purity", tm.purity},
      {"tracking_completeness", tm.completeness},
      {"tracked_stars", tm.eligible_stars},
      {"fragmented_stars", tm.fragmented_stars},
      {"seconds", {{"simulate", t_sim}, {"extract", t_extract}, {"track", t_track}}}};
  {
    AtomicFile f(out.file("report.md"));
    f.stream() << report;
    f.commit();
    AtomicFile m(out.file("metrics.json"));
    m.stream() << metrics.dump(2) << "\n";
    m.commit();
  }
  // report.html: plots of whatever the folder holds (commands in it name --out, not the
  // temporary folder).
  report::write_report(out.path(), out.file("report.html"), a.out);
  out.commit();
  std::fputs(report.c_str(), stdout);
  std::fputs(fmt::format("\nwrote {}/: simulated/ (frames + truth), points.csv, tracks.csv, "
                         "trail.png, report.md, metrics.json\n",
                         a.out)
                 .c_str(),
             stdout);
}

}  // namespace

void add_demo_command(CLI::App& app) {
  auto a = std::make_shared<DemoArgs>();
  auto* cmd = app.add_subcommand(
      "demo",
      "Run the pipeline on the default scenario (the paper's sensor): simulate → extract → "
      "track → evaluate against truth");
  cmd->add_option("--out", a->out, "output folder (replaced as a whole at the end)")
      ->capture_default_str();
  cmd->add_option("--preset", a->preset, "scenario preset")->capture_default_str();
  cmd->add_option("--frames", a->frames, "number of frames to simulate")->capture_default_str();
  cmd->add_option("--seed", a->seed, "random seed")->capture_default_str();
  cmd->add_option("--threads", a->threads, "threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--method", a->method, "centroid method: cog, iwcog, gauss, streak")
      ->capture_default_str();
  cmd->callback([a] { run_demo(*a); });
}

}  // namespace startrail::cli
