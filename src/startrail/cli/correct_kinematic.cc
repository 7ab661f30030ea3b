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

#include "startrail/attitude/attitude_file.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/simulate/scenario.h"
#include "startrail/track/trajectory.h"

namespace startrail::cli {

namespace fs = std::filesystem;

namespace {

// A scenario.json gives camera and timing; a camera.json (attitude/attitude_file.h) only the
// camera, so the exposure must come from --exposure.
void load_camera_and_timing(const KinematicCliOptions& o, CameraModel& camera,
                            KinematicTiming& timing) {
  const std::string& path = o.camera;
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("cannot open camera file '{}'", path));
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", path, e.what()));
  }
  const std::string format = j.is_object() && j.contains("format") && j["format"].is_string()
                                 ? j["format"].get<std::string>()
                                 : "";
  if (format == "startrail.scenario") {
    const ScenarioConfig c = load_scenario(path);
    camera = c.camera;
    timing.exposure_s = c.imaging.exposure_s;
    timing.line_time_s = c.imaging.line_time_s;
  } else if (format == "startrail.camera") {
    camera = load_camera_json(path);
    if (o.exposure_s < 0)
      throw Error(
          fmt::format("{}: a camera file has no exposure time: give --exposure (s) and, "
                      "for a rolling shutter, --line-time (s)",
                      path));
    timing.line_time_s = 0;
  } else {
    throw Error(
        fmt::format("{}: expected \"format\": \"startrail.scenario\" or "
                    "\"startrail.camera\"",
                    path));
  }
  if (o.exposure_s >= 0) timing.exposure_s = o.exposure_s;
  if (o.line_time_s >= 0) timing.line_time_s = o.line_time_s;
}

}  // namespace

void add_kinematic_options(CLI::App& cmd, KinematicCliOptions& a) {
  KinematicOptions& o = a.options;
  cmd.add_option("--camera", a.camera,
                 "kinematic: scenario.json (camera, exposure, line time) or camera.json "
                 "(startrail.camera; needs --exposure)");
  cmd.add_option("--rates", a.rates,
                 "kinematic: per-frame CSV to write: frame,time_s,wx,wy,wz,sigma_wx,sigma_wy,"
                 "sigma_wz (sensor frame, rad/s), q0..q3 (relative attitude v(t) = q * "
                 "v(t_first), Hamilton scalar-first), points,outliers,chi2_per_dof,misfit");
  cmd.add_option("--exposure", a.exposure_s, "kinematic: exposure time, s (default: scenario)");
  cmd.add_option("--line-time", a.line_time_s,
                 "kinematic: rolling-shutter line time, s (0 = global shutter; default: "
                 "scenario)");
  cmd.add_option("--min-order", o.min_rate_order,
                 "kinematic: lowest polynomial order of the rotation vector in time (1 = "
                 "constant rate, 2 = rate + drift)")
      ->capture_default_str();
  cmd.add_option("--max-order", o.max_rate_order,
                 "kinematic: highest order; chosen by the Bayesian information criterion")
      ->capture_default_str();
  cmd.add_option("--loss", a.loss, "kinematic: robust loss: huber, cauchy or none")
      ->capture_default_str()
      ->check(CLI::IsMember({"huber", "cauchy", "none"}));
  cmd.add_option("--loss-scale", o.loss_scale_sigmas, "kinematic: robust loss scale, σ")
      ->capture_default_str();
  cmd.add_option("--outlier-sigmas", o.outlier_sigmas,
                 "kinematic: a point farther than this many σ from the model is an outlier "
                 "(rejected, left uncorrected: status no_candidate)")
      ->capture_default_str();
  cmd.add_option("--sigma", o.fallback_sigma_px,
                 "kinematic: centroid σ per axis for points without sigma_xy, px")
      ->capture_default_str();
  cmd.add_option("--misfit-chi2", o.misfit_chi2,
                 "kinematic: window χ²/dof above which its frames are model_misfit")
      ->capture_default_str();
  cmd.add_option("--min-points", o.min_points_per_trajectory,
                 "kinematic: trajectories with fewer points in a window are not fitted")
      ->capture_default_str();
  cmd.add_option("--fit-window", o.window_frames,
                 "kinematic: fit in overlapping windows of this many frames (0 = one fit)")
      ->capture_default_str();
  cmd.add_option("--fit-overlap", o.overlap_frames,
                 "kinematic: frames shared by consecutive windows")
      ->capture_default_str();
  cmd.add_option("--refine", a.refine,
                 "kinematic: also fit camera parameters: comma list of f (focal length), pp "
                 "(principal point), k1 (radial distortion)");
}

std::string rates_csv(const std::vector<KinematicFrame>& frames) {
  std::string s =
      "frame,time_s,wx,wy,wz,sigma_wx,sigma_wy,sigma_wz,q0,q1,q2,q3,points,outliers,"
      "chi2_per_dof,misfit\n";
  for (const KinematicFrame& f : frames) {
    const Eigen::Quaterniond& q = f.relative_attitude;
    s += fmt::format(
        "{},{},{:.9e},{:.9e},{:.9e},{:.3e},{:.3e},{:.3e},{:.12f},{:.12f},{:.12f},{:.12f},{},{},"
        "{:.4f},{}\n",
        f.frame, f.time_s, f.omega.x(), f.omega.y(), f.omega.z(), f.omega_sigma.x(),
        f.omega_sigma.y(), f.omega_sigma.z(), q.w(), q.x(), q.y(), q.z(), f.points, f.outliers,
        f.chi2_per_dof, f.misfit ? 1 : 0);
  }
  return s;
}

KinematicCliRun run_kinematic(const std::vector<Trajectory>& tracks, const std::string& tracks_path,
                              const KinematicCliOptions& a, int width, int height) {
  if (a.camera.empty())
    throw Error("--method kinematic needs --camera (scenario.json or camera.json)");
  KinematicOptions o = a.options;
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
  CameraModel camera;
  KinematicTiming timing;
  load_camera_and_timing(a, camera, timing);
  if ((width && width != camera.width) || (height && height != camera.height))
    throw Error(fmt::format("{}: the camera is {} x {} px but --width/--height say {} x {}",
                            a.camera, camera.width, camera.height, width, height));
  KinematicResult r;
  try {
    r = correct_kinematic(tracks, camera, timing, o);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", tracks_path, e.what()));
  }
  KinematicCliRun run;
  run.points = std::move(r.points);
  if (!a.rates.empty()) run.rates_csv = rates_csv(r.frames);
  run.report =
      fmt::format("method:            kinematic (camera {}, exposure {} s, line time {} s)\n",
                  a.camera, timing.exposure_s, timing.line_time_s);
  run.report += r.summary.brief_report() + "\n";
  if (r.summary.misfit_frames > 0)
    run.report += fmt::format(
        "warning: {} frame(s) where the rigid-rotation model does not fit: their points have "
        "status model_misfit and are not corrected\n",
        r.summary.misfit_frames);
  if (o.refine_focal_length || o.refine_principal_point || o.refine_radial_k1)
    run.report += fmt::format(
        "refined camera:    focal length {:.6f} mm, principal point ({:.3f}, {:.3f}) px, k1 "
        "{:.6g}\n",
        r.camera.focal_length_mm, r.camera.principal_x(), r.camera.principal_y(), r.camera.k1);
  return run;
}

}  // namespace startrail::cli
