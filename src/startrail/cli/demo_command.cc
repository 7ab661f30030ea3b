// `startrail demo`: the whole pipeline so far on the built-in default scenario (the paper's
// star sensor): simulate frames with truth → extract star points → track trajectories →
// fit the ellipsoid model → correct → evaluate every stage against the truth, with a
// star-trail picture and a Markdown report.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "startrail/attitude/attitude_file.h"
#include "startrail/attitude/attitude_metrics.h"
#include "startrail/cli/commands.h"
#include "startrail/cli/option_checks.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/core/star_point.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/evaluate/correction_evaluation.h"
#include "startrail/evaluate/point_matching.h"
#include "startrail/evaluate/track_labels.h"
#include "startrail/evaluate/truth.h"
#include "startrail/experiment/attitude_comparison.h"
#include "startrail/experiment/correction_method.h"
#include "startrail/experiment/experiment.h"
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
  bool force = false;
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

  OutputPlan plan;
  const std::filesystem::path out = plan.add_folder("--out", a.out, a.force);
  const auto sim_dir = out / "simulated";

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
  write_star_points(out / "points.csv", points);
  double t_extract = seconds_since(t0);

  // 3. Track.
  t0 = std::chrono::steady_clock::now();
  TrackResult tracks = track_star_points(points);
  write_trajectories(out / "tracks.csv", tracks.trajectories);
  double t_track = seconds_since(t0);
  Image stack = max_stack(frames);
  write_png_rgb(out / "trail.png", render_star_trail(tracks.trajectories, {}, &stack));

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

  // 5. Fit the ellipsoid model on the trajectories of ≥ N points and correct every point
  // (the paper's simulation settings: N = 100, ε = 2 px), each method in turn.
  t0 = std::chrono::steady_clock::now();
  const int samples = 100;
  std::vector<Trajectory> fit_on;
  for (const Trajectory& t : tracks.trajectories)
    if (static_cast<int>(t.size()) >= std::min(samples, a.frames)) fit_on.push_back(t);
  std::string correction_table;
  nlohmann::json correction = nlohmann::json::object();
  bool first_method = true;
  std::vector<std::pair<std::string, std::vector<CorrectedPoint>>> corrected;  // for the attitude
  for (const CorrectionMethod& cm : default_methods(samples, 2.0, a.seed, config)) {
    const MethodOutcome o = cm.run(fit_on, tracks.trajectories);
    corrected.emplace_back(cm.name, o.points);
    const CorrectionEvaluation e = evaluate_correction(o.points, truth);
    if (first_method) write_corrected_points(out / "corrected.csv", o.points);
    if (cm.name == "kinematic") write_corrected_points(out / "corrected_kinematic.csv", o.points);
    first_method = false;
    const CorrectionGroup* c = e.group("corrected");
    const CorrectionGroup* all = e.group("all");
    auto val = [](const CorrectionGroup* g, bool after) {
      if (!g || g->before.n == 0) return nlohmann::json(nullptr);
      return nlohmann::json(after ? g->after.rms_px : g->before.rms_px);
    };
    const double us = o.points.empty() ? 0 : 1e6 * o.seconds_correct / double(o.points.size());
    correction[cm.name] = {
        {"description", cm.description},
        {"error", o.error},
        {"fit_trajectories", o.fit_trajectories},
        {"fraction_corrected", e.fraction_corrected()},
        {"corrected_points", c ? c->points : 0},
        {"rms_before_px", val(c, false)},
        {"rms_after_px", val(c, true)},
        {"rms_all_before_px", val(all, false)},
        {"rms_all_after_px", val(all, true)},
        {"paper_metric_before_px2", c && c->before.n > 1
                                        ? nlohmann::json(c->before.paper_metric_px2)
                                        : nlohmann::json(nullptr)},
        {"paper_metric_after_px2",
         c && c->after.n > 1 ? nlohmann::json(c->after.paper_metric_px2) : nlohmann::json(nullptr)},
        {"seconds_fit", o.seconds_fit},
        {"us_per_point", us}};
    correction_table += fmt::format("### {} ({})\n\n", cm.name, cm.description);
    if (!o.error.empty()) correction_table += fmt::format("not fitted: {}\n\n", o.error);
    correction_table +=
        fmt::format("fitted on {} trajectories in {:.2f} ms, {:.2f} µs per point\n\n```\n{}```\n\n",
                    o.fit_trajectories, 1e3 * o.seconds_fit, us, e.to_text());
  }

  // 6. Attitude before / after correction (experiment/attitude_comparison.h): the stars
  // identified once, the attitude re-estimated from the same stars for the measured points,
  // each method's corrected points and the true positions, graded against truth_frames.csv.
  const auto t_att0 = std::chrono::steady_clock::now();
  ChainResult chain;
  chain.config = config;
  chain.truth = truth;
  chain.points = points;
  chain.trajectories = tracks.trajectories;
  for (const TruthAttitude& t : read_truth_attitudes(sim_dir / "truth_frames.csv")) {
    FrameTruth f;
    f.frame = t.frame;
    f.attitude = t.q;
    chain.frames.push_back(f);
  }
  const AttitudeComparisonOptions attitude_options;
  AttitudeDatabaseCache databases(attitude_options);
  std::vector<PositionVariant> variants;
  for (const auto& [name, pts] : corrected) variants.push_back({name, &pts});
  const DatasetAttitude attitude =
      compare_attitude(chain, variants, databases.for_scenario(config), attitude_options);
  nlohmann::json attitude_json = {{"frames", attitude.truth.size()},
                                  {"frames_identified", attitude.frames_identified},
                                  {"points_dropped_edge", attitude.points_dropped_edge},
                                  {"database_seconds", databases.seconds_build()},
                                  {"variants", nlohmann::json::object()}};
  for (const AttitudeVariant& v : attitude.variants) {
    nlohmann::json st = nlohmann::json::object();
    for (const auto& [k, x] : attitude_values(attitude, v))
      st[k] = std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr);
    attitude_json["variants"][v.name] = st;
    if (v.name == kTruePositionsVariant) continue;
    write_attitude_csv(v.name == kUncorrectedVariant ? out / "attitude.csv"
                                                     : out / ("attitude_" + v.name + ".csv"),
                       variant_solutions(attitude, v));
  }
  attitude_json["seconds"] = seconds_since(t_att0);

  std::string report = fmt::format(
      "# startrail demo: preset '{}', {} frames, seed {}\n\n"
      "| stage | result |\n|---|---|\n"
      "| simulate | {} frames, {:.1f} stars/frame ({}–{}), rate {:.4f} °/s, smear {:.2f} px "
      "mean, {:.2f} s |\n"
      "| extract ({}) | {} points, completeness {:.4f}, false {:.2f}/frame, centroid RMS "
      "{:.4f} px vs exposure-averaged truth ({:.4f} px vs mid-exposure), {:.2f} s |\n"
      "| track | {} trajectories, mean length {:.1f}, purity {:.4f}, completeness {:.4f}, "
      "{} of {} stars fragmented, {:.3f} s |\n\n"
      "## Centroids against truth\n\n```\n{}```\n\n"
      "## Correction: before / after against the truth (position at the frame time)\n\n{}"
      "## Attitude before / after correction (the paper's Tables 6-7)\n\n```\n{}```\n",
      a.preset, a.frames, a.seed, sim.frames, sim.stars_mean, sim.stars_min, sim.stars_max,
      sim.rate_deg_s_mean, sim.smear_px_mean, t_sim, a.method, points.size(), match.completeness(),
      match.false_per_frame(), match.rms_avg_px, match.rms_mid_px, t_extract,
      tracks.trajectories.size(), tracks.stats.mean_length, tm.purity, tm.completeness,
      tm.fragmented_stars, tm.eligible_stars, t_track, match.to_text(), correction_table,
      attitude_table(attitude));
  const double t_correct = seconds_since(t0) - attitude_json["seconds"].get<double>();
  nlohmann::json metrics = {{"format", "startrail.demo-metrics"},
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
                            {"correction", correction},
                            {"attitude", attitude_json},
                            {"seconds",
                             {{"simulate", t_sim},
                              {"extract", t_extract},
                              {"track", t_track},
                              {"fit_correct_evaluate", t_correct}}}};
  {
    AtomicFile f(out / "report.md");
    f.stream() << report;
    f.commit();
    AtomicFile m(out / "metrics.json");
    m.stream() << metrics.dump(2) << "\n";
    m.commit();
  }
  // report.html: plots of whatever the folder holds (commands in it name --out, not the
  // temporary folder).
  report::write_report(out, out / "report.html", a.out);
  plan.commit();
  std::fputs(report.c_str(), stdout);
  std::fputs(fmt::format("\nwrote {}/: simulated/ (frames + truth), points.csv, tracks.csv, "
                         "trail.png, corrected.csv, attitude*.csv, report.md, metrics.json\n",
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
      "track → fit → correct → evaluate against truth");
  cmd->add_option("--out", a->out,
                  "output folder, replaced as a whole at the end; an existing folder only if "
                  "it is empty or startrail wrote it (else --force)")
      ->capture_default_str();
  cmd->add_flag("--force", a->force,
                "let --out replace an existing non-empty folder that startrail did not write");
  cmd->add_option("--preset", a->preset, "scenario preset")->capture_default_str();
  cmd->add_option("--frames", a->frames, "number of frames to simulate")
      ->capture_default_str()
      ->check(whole_in_range(2, 100000, "frames"));
  cmd->add_option("--seed", a->seed, "random seed")->capture_default_str();
  cmd->add_option("--threads", a->threads, "threads (0 = all cores)")
      ->capture_default_str()
      ->check(whole_in_range(0, 1024));
  cmd->add_option("--method", a->method, "centroid method: cog, iwcog, gauss, streak")
      ->capture_default_str();
  cmd->callback([a] { run_demo(*a); });
}

}  // namespace startrail::cli
