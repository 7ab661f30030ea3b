// `startrail correct --method kinematic` glue: read trajectories and a camera, fit the
// kinematic model (correct/kinematic_model.h), write corrected points and per-frame rates.
#include "startrail/cli/correct_kinematic.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "startrail/cli/commands.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/simulate/scenario.h"
#include "startrail/track/trajectory.h"

namespace startrail::cli {

namespace fs = std::filesystem;

void load_camera_and_timing(const std::string& path, CameraModel& camera, KinematicTiming& timing) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open the camera file", path));
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", path, e.what()));
  }
  if (!j.is_object() || !j.contains("format") || !j["format"].is_string())
    throw Error(
        fmt::format("{}: expected a JSON object with \"format\": \"startrail.scenario\" "
                    "or \"startrail.camera\"",
                    path));
  const std::string format = j["format"].get<std::string>();
  if (format == "startrail.scenario") {
    const ScenarioConfig c = load_scenario(path);
    camera = c.camera;
    timing.exposure_s = c.imaging.exposure_s;
    timing.line_time_s = c.imaging.line_time_s;
    return;
  }
  if (format != "startrail.camera")
    throw Error(
        fmt::format("{}: format \"{}\": expected \"startrail.scenario\" or "
                    "\"startrail.camera\"",
                    path, format));
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    throw Error(fmt::format("{}: version: expected 1", path));
  if (!j.contains("camera") || !j["camera"].is_object())
    throw Error(fmt::format("{}: camera: expected an object (as in scenario.json)", path));
  for (const auto& [key, value] : j.items())
    if (key != "format" && key != "version" && key != "camera" && key != "exposure_s" &&
        key != "line_time_s")
      throw Error(
          fmt::format("{}: unknown key \"{}\" (expected format, version, camera, "
                      "exposure_s, line_time_s)",
                      path, key));
  // The camera object is read exactly as a scenario's (same keys, same checks).
  nlohmann::json s = {{"format", "startrail.scenario"}, {"version", 1}, {"camera", j["camera"]}};
  camera = scenario_from_json(s, path).camera;
  camera.validate();
  auto number = [&](const char* key, double& v) {
    if (!j.contains(key)) return;
    if (!j[key].is_number() || !std::isfinite(j[key].get<double>()) || j[key].get<double>() < 0)
      throw Error(fmt::format("{}: {}: expected a number ≥ 0 (seconds)", path, key));
    v = j[key].get<double>();
  };
  number("exposure_s", timing.exposure_s);
  number("line_time_s", timing.line_time_s);
}

void add_correct_kinematic_options(CLI::App& cmd, CorrectKinematicArgs& a) {
  KinematicOptions& o = a.options;
  cmd.add_option("--rates", a.rates,
                 "Per-frame CSV to write: frame,time_s,wx,wy,wz,sigma_wx,sigma_wy,sigma_wz "
                 "(sensor frame, rad/s), q0..q3 (relative attitude: v(t) = q * v(t_first), "
                 "Hamilton scalar-first), points,outliers,chi2_per_dof,misfit");
  cmd.add_option("--exposure", a.exposure_s, "Exposure time, s (default: from the camera file)");
  cmd.add_option("--line-time", a.line_time_s,
                 "Rolling-shutter line time, s (0 = global shutter; default: from the camera "
                 "file)");
  cmd.add_option("--min-order", o.min_rate_order,
                 "Lowest polynomial order of the rotation vector in time (1 = constant rate)")
      ->capture_default_str();
  cmd.add_option("--max-order", o.max_rate_order,
                 "Highest order; chosen between by the Bayesian information criterion")
      ->capture_default_str();
  cmd.add_option("--loss", a.loss, "Robust loss: huber, cauchy or none")
      ->capture_default_str()
      ->check(CLI::IsMember({"huber", "cauchy", "none"}));
  cmd.add_option("--loss-scale", o.loss_scale_sigmas, "Robust loss scale, σ")
      ->capture_default_str();
  cmd.add_option("--outlier-sigmas", o.outlier_sigmas,
                 "A point farther than this many σ from the model is an outlier (left "
                 "uncorrected, status no_candidate)")
      ->capture_default_str();
  cmd.add_option("--sigma", o.fallback_sigma_px,
                 "Centroid σ per axis for points without sigma_xy, px")
      ->capture_default_str();
  cmd.add_option("--misfit-chi2", o.misfit_chi2,
                 "χ²/dof of a window or frame above which it is a model misfit")
      ->capture_default_str();
  cmd.add_option("--min-points", o.min_points_per_trajectory,
                 "Trajectories with fewer points in a window are not fitted")
      ->capture_default_str();
  cmd.add_option("--window", o.window_frames,
                 "Fit in overlapping windows of this many frames (0 = one fit of all)")
      ->capture_default_str();
  cmd.add_option("--overlap", o.overlap_frames, "Frames shared by consecutive windows")
      ->capture_default_str();
  cmd.add_option("--refine", a.refine,
                 "Also fit camera parameters: comma list of f (focal length), pp (principal "
                 "point), k1 (radial distortion)");
  cmd.add_flag("--quiet,-q", a.quiet, "Print nothing on success");
}

void run_correct_kinematic(const CorrectKinematicArgs& a) {
  CorrectKinematicArgs args = a;
  KinematicOptions& o = args.options;
  o.loss = a.loss == "cauchy" ? KinematicOptions::Loss::kCauchy
           : a.loss == "none" ? KinematicOptions::Loss::kNone
                              : KinematicOptions::Loss::kHuber;
  if (!a.refine.empty()) {
    std::stringstream ss(a.refine);
    std::string item;
    while (std::getline(ss, item, ',')) {
      if (item == "f")
        o.refine_focal_length = true;
      else if (item == "pp")
        o.refine_principal_point = true;
      else if (item == "k1")
        o.refine_radial_k1 = true;
      else
        throw Error(fmt::format("--refine: unknown parameter '{}' (expected f, pp, k1)", item));
    }
  }
  o.validate();
  for (const std::string* out : {&a.out, &a.rates}) {
    if (out->empty()) continue;
    std::error_code ec;
    if (fs::equivalent(*out, a.tracks, ec) || fs::equivalent(*out, a.camera, ec))
      throw Error(fmt::format("output {} would replace an input", *out));
  }
  if (!a.rates.empty() && fs::absolute(a.rates) == fs::absolute(a.out))
    throw Error("--rates and --out name the same file");

  CameraModel camera;
  KinematicTiming timing;
  load_camera_and_timing(a.camera, camera, timing);
  if (a.exposure_s >= 0) timing.exposure_s = a.exposure_s;
  if (a.line_time_s >= 0) timing.line_time_s = a.line_time_s;
  const std::vector<Trajectory> tracks = read_trajectories(a.tracks);
  if (tracks.empty()) throw Error(fmt::format("{}: no trajectories (header only)", a.tracks));

  KinematicResult r;
  try {
    r = correct_kinematic(tracks, camera, timing, o);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", a.tracks, e.what()));
  }

  // Both outputs are written to temporaries and renamed together.
  AtomicFile corrected(a.out);
  write_corrected_points(corrected.path(), r.points);
  std::unique_ptr<AtomicFile> rates;
  if (!a.rates.empty()) {
    rates = std::make_unique<AtomicFile>(a.rates);
    std::ofstream& s = rates->stream();
    s << "frame,time_s,wx,wy,wz,sigma_wx,sigma_wy,sigma_wz,q0,q1,q2,q3,points,outliers,"
         "chi2_per_dof,misfit\n";
    for (const KinematicFrame& f : r.frames) {
      const Eigen::Quaterniond& q = f.relative_attitude;
      s << fmt::format(
          "{},{},{:.9e},{:.9e},{:.9e},{:.3e},{:.3e},{:.3e},{:.12f},{:.12f},{:.12f},"
          "{:.12f},{},{},{:.4f},{}\n",
          f.frame, f.time_s, f.omega.x(), f.omega.y(), f.omega.z(), f.omega_sigma.x(),
          f.omega_sigma.y(), f.omega_sigma.z(), q.w(), q.x(), q.y(), q.z(), f.points, f.outliers,
          f.chi2_per_dof, f.misfit ? 1 : 0);
    }
  }
  if (rates) rates->commit();
  corrected.commit();
  if (a.quiet) return;
  std::printf("%s\n", r.summary.brief_report().c_str());
  if (r.summary.misfit_frames > 0)
    std::printf(
        "warning: %d frame(s) where the rigid-rotation model does not fit: their points "
        "have status model_misfit and are not corrected\n",
        r.summary.misfit_frames);
  if (o.refine_focal_length || o.refine_principal_point || o.refine_radial_k1)
    std::printf("refined camera: focal length %.6f mm, principal point (%.3f, %.3f) px, k1 %.6g\n",
                r.camera.focal_length_mm, r.camera.principal_x(), r.camera.principal_y(),
                r.camera.k1);
  std::printf("wrote %s%s%s\n", a.out.c_str(), a.rates.empty() ? "" : " and ", a.rates.c_str());
}

// Temporary registration until `startrail correct --method kinematic` exists.
void add_correct_kinematic_command(CLI::App& app) {
  auto args = std::make_shared<CorrectKinematicArgs>();
  auto* cmd = app.add_subcommand(
      "correct-kinematic",
      "Kinematic correction of dynamic imaging errors: fit one rigid rotation R(t) of the "
      "sensor and one direction per star to all trajectories (exposure average and rolling "
      "shutter modelled), write the points at mid-exposure (x_corr, y_corr, sigma_corr, "
      "status) and optionally the angular rate per frame");
  cmd->add_option("tracks", args->tracks, "Trajectories CSV (from 'track')")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--camera", args->camera, "scenario.json or camera.json (startrail.camera)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out,-o", args->out, "Corrected points CSV to write")->required();
  add_correct_kinematic_options(*cmd, *args);
  cmd->callback([args] { run_correct_kinematic(*args); });
}

}  // namespace startrail::cli
