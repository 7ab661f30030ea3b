// `startrail attitude`: star identification and attitude for every frame of a star point file.
//   startrail attitude points.csv --camera scenario.json|camera.json --out attitude.csv
// and `startrail evaluate attitude attitude.csv --truth truth_frames.csv`.
#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "startrail/attitude/attitude_file.h"
#include "startrail/attitude/attitude_metrics.h"
#include "startrail/attitude/star_identifier.h"
#include "startrail/cli/attitude_cli_common.h"
#include "startrail/cli/commands.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/simulate/observer_velocity.h"
#include "startrail/simulate/scenario.h"

namespace startrail::cli {
namespace {

std::string json_format_of(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("cannot open '{}'", path));
  try {
    nlohmann::json j = nlohmann::json::parse(in);
    if (j.is_object() && j.contains("format") && j["format"].is_string())
      return j["format"].get<std::string>();
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", path, e.what()));
  }
  throw Error(
      fmt::format("{}: no \"format\" field (expected startrail.scenario or "
                  "startrail.camera)",
                  path));
}

}  // namespace

void add_attitude_command(CLI::App& app) {
  struct Args {
    std::string points, camera, out, database;
    bool use_corrected = false, no_aberration = false, no_tracking = false, quiet = false;
    double epoch = 0;
    double mag = 6.5, fov_tolerance = SolveOptions{}.fov_tolerance;
    double threshold = SolveOptions{}.false_match_threshold;
    std::string refine = "focal";
    std::string parity = "normal";
  };
  auto a = std::make_shared<Args>();
  auto screening = std::make_shared<ScreeningArgs>();
  auto* cmd = app.add_subcommand(
      "attitude",
      "Identify the stars and compute the attitude of every frame of a points CSV (tracking "
      "from frame to frame, lost-in-space when tracking fails)");
  cmd->add_option("points", a->points,
                  "points.csv (extract / simulate --points-only) or, with --use-corrected, a "
                  "corrected-points CSV")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--camera", a->camera,
                  "scenario.json (from simulate; also gives the time and orbit for aberration) "
                  "or camera.json (format startrail.camera)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out,
                  "attitude CSV (frame,time_s,q0..q3 Hamilton scalar-first inertial→sensor,"
                  "matched,status,residual_arcsec,mode,sigma_cross_arcsec,sigma_roll_arcsec,…)")
      ->required();
  cmd->add_option("--database", a->database,
                  "pattern database from `startrail database` (default: built in memory)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--use-corrected", a->use_corrected,
                "read x_corr, y_corr (and sigma_corr) of a corrected-points file");
  cmd->add_flag("--no-aberration", a->no_aberration,
                "solve against mean catalog places (default with a scenario: catalog directions "
                "aberrated by the Earth's and the satellite's velocity, the true attitude)");
  cmd->add_option("--epoch", a->epoch,
                  "Julian epoch of the observation for star proper motions (default: the "
                  "scenario's start, else 2000.0)");
  cmd->add_flag("--no-tracking", a->no_tracking, "lost-in-space for every frame");
  cmd->add_option("--mag", a->mag, "catalog limit of an in-memory database")->capture_default_str();
  cmd->add_option("--fov-tolerance", a->fov_tolerance, "relative uncertainty of the focal length")
      ->capture_default_str();
  cmd->add_option("--false-match-threshold", a->threshold,
                  "bound on the probability of a false identification per frame")
      ->capture_default_str();
  cmd->add_option("--refine", a->refine,
                  "camera parameters refined with the attitude per frame: none, focal, or focal "
                  "joined by '+' with center, k1, k2, k3, tangential (e.g. focal+center+k1); freed "
                  "only when "
                  "the frame's stars support them (the summary says how often)")
      ->check(check_camera_refinement)
      ->capture_default_str();
  cmd->add_option("--parity", a->parity,
                  "image parities lost-in-space searches: normal, mirrored (points of a "
                  "left-right flipped image: solved as x -> width - 1 - x, q and the camera "
                  "those of the un-mirrored image, column mirrored = 1), or auto (normal, then "
                  "mirrored when normal gives no answer, each at half the false-match "
                  "threshold); a frame solved mirrored is tracked mirrored")
      ->check(check_parity)
      ->capture_default_str();
  add_screening_options(cmd, screening);
  cmd->add_flag("--quiet", a->quiet, "no summary on stdout");
  cmd->callback([a, screening] {
    OutputPlan plan;  // never an input (same file by any name), checked before any work
    for (const std::string& in : {a->points, a->camera, a->database}) plan.add_input(in);
    const std::filesystem::path out = plan.add_file("--out", a->out);
    const std::string fmt_name = json_format_of(a->camera);
    CameraModel camera;
    std::optional<ScenarioConfig> scenario;
    double epoch = 2000.0;
    if (fmt_name == "startrail.scenario") {
      scenario = load_scenario(a->camera);
      camera = scenario->camera;
      epoch = scenario->catalog_epoch_jyear();
    } else if (fmt_name == "startrail.camera") {
      camera = load_camera_json(a->camera);
    } else {
      throw Error(
          fmt::format("{}: format '{}' is neither startrail.scenario nor "
                      "startrail.camera",
                      a->camera, fmt_name));
    }
    std::vector<StarPoint> points;
    if (a->use_corrected) {
      for (const auto& c : read_corrected_points(a->points)) {
        StarPoint p = c.point;
        p.x = c.x_corr;
        p.y = c.y_corr;
        if (c.sigma_corr > 0) p.sigma_xy = c.sigma_corr;
        points.push_back(p);
      }
    } else {
      points = read_star_points(a->points);
    }
    if (points.empty()) throw Error(fmt::format("{}: no star points", a->points));
    if (a->epoch != 0) epoch = a->epoch;
    PatternDatabase db = database_for(a->database, camera, a->mag, epoch, a->quiet);
    SolveOptions o;
    o.fov_tolerance = a->fov_tolerance;
    o.false_match_threshold = a->threshold;
    o.tracking = !a->no_tracking;
    o.parity = parse_parity(a->parity);
    const CameraParameters refine = parse_camera_parameters(a->refine);
    o.refine_focal_length = refine.focal;
    o.camera_refinement.parameters = refine;
    screening->apply(o);
    std::string aberration = "none (mean catalog places)";
    if (scenario && scenario->imaging.aberration && !a->no_aberration) {
      o.observer_velocity_km_s = scenario_observer_velocity(*scenario);
      aberration = "annual + orbital (true attitude)";
    }
    auto sol = solve_sequence(points, camera, db, o);
    write_attitude_csv(out, sol);
    plan.commit();
    if (a->quiet) return;
    int solved = 0, tracked = 0, mirrored = 0;
    double ms = 0;
    for (const auto& s : sol) {
      solved += s.solved;
      mirrored += s.solved && s.mirrored;
      tracked += s.mode == SolveMode::kTracking;
      ms += s.time_ms;
    }
    std::printf(
        "frames %zu, solved %d (%d tracking, %d lost-in-space; %d mirrored), %.3f ms per frame; "
        "aberration: %s\nwrote %s\n",
        sol.size(), solved, tracked, solved - tracked, mirrored,
        sol.empty() ? 0.0 : ms / static_cast<double>(sol.size()), aberration.c_str(),
        a->out.c_str());
    int unresolved = 0, flagged = 0, outliers = 0;
    for (const auto& s : sol)
      unresolved += s.dropped_unresolved, flagged += s.dropped_flagged,
          outliers += s.dropped_outliers;
    std::printf(
        "left out of the fits: %d stars with an unresolved catalog neighbour, %d flagged, %d "
        "outliers (columns dropped_*)\n",
        unresolved, flagged, outliers);
    if (refine.beyond_focal()) {
      int applied = 0;
      const FrameSolution* last = nullptr;
      for (const auto& s : sol)
        if (s.solved && s.camera_refinement.valid) ++applied, last = &s;
      std::printf("camera refinement (--refine %s): applied in %d of %d solved frames",
                  a->refine.c_str(), applied, solved);
      if (last)
        std::printf(
            "; last (frame %d, %s): focal %.2f px, principal point (%.2f, %.2f) px, "
            "k1 %.5f, k2 %.5f, k3 %.5f, p1 %.3g, p2 %.3g",
            last->frame, to_string(last->camera_refinement.freed).c_str(), last->camera.focal_px(),
            last->camera.principal_x(), last->camera.principal_y(), last->camera.k1,
            last->camera.k2, last->camera.k3, last->camera.p1, last->camera.p2);
      std::printf("\n");
    }
  });
}

void add_evaluate_attitude_command(CLI::App& app) {
  CLI::App* evaluate = app.get_subcommand("evaluate");
  struct Args {
    std::string input, truth;
    bool json = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = evaluate->add_subcommand(
      "attitude",
      "Attitude error against truth_frames.csv: mean |Δq| per component (paper Table 7), error "
      "angle cross-boresight / roll (mean, RMS, p95), fraction solved");
  cmd->add_option("attitude", a->input, "attitude.csv from `startrail attitude`")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--truth", a->truth, "truth_frames.csv from `startrail simulate`")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_flag("--json", a->json, "also print one JSON object on the last line");
  cmd->callback([a] {
    AttitudeEvaluation ev =
        evaluate_attitude(read_attitude_csv(a->input), read_truth_attitudes(a->truth));
    std::fputs(ev.to_text().c_str(), stdout);
    if (a->json) std::printf("%s\n", ev.to_json().c_str());
  });
}

}  // namespace startrail::cli
