#pragma once
// `startrail correct --method kinematic`: the kinematic model's options and run, called by
// correct_command.cc (correct/kinematic_model.h does the work).
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "startrail/correct/corrected_point.h"
#include "startrail/correct/kinematic_model.h"
#include "startrail/track/trajectory.h"

namespace startrail::cli {

struct KinematicCliOptions {
  std::string camera;  // scenario.json (startrail.scenario) or camera.json (startrail.camera)
  std::string rates;   // optional per-frame rates CSV to write
  double exposure_s = -1, line_time_s = -1;  // < 0: from the scenario file
  std::string refine;                        // comma list of f, pp, k1
  std::string loss = "huber";
  KinematicOptions options;
};

// Adds --camera, --rates, --exposure, --line-time, --min-order, --max-order, --loss,
// --loss-scale, --outlier-sigmas, --sigma, --misfit-chi2, --min-points, --fit-window,
// --fit-overlap, --refine.
void add_kinematic_options(CLI::App& cmd, KinematicCliOptions& o);

struct KinematicCliRun {
  std::vector<CorrectedPoint> points;  // input order
  std::string rates_csv;               // contents of --rates (empty without it)
  std::string report;                  // printed unless --quiet
};

// Camera and timing from the camera file (+ --exposure/--line-time), checked against the
// image size (width/height > 0), then the fit. Error naming the file for bad input.
KinematicCliRun run_kinematic(const std::vector<Trajectory>& tracks, const std::string& tracks_path,
                              const KinematicCliOptions& o, int width, int height);

// Per-frame CSV: frame,time_s,wx,wy,wz,sigma_wx,sigma_wy,sigma_wz (sensor frame, rad/s),
// q0,q1,q2,q3 (relative attitude v(t) = q * v(t_first), Hamilton scalar-first),
// points,outliers,chi2_per_dof,misfit (0/1).
std::string rates_csv(const std::vector<KinematicFrame>& frames);

}  // namespace startrail::cli
