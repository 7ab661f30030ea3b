#pragma once
// The kinematic correction's command-line glue, for `startrail correct --method kinematic`
// (and, until that command exists, `startrail correct-kinematic`).
#include <CLI/CLI.hpp>
#include <string>

#include "startrail/correct/kinematic_model.h"

namespace startrail::cli {

struct CorrectKinematicArgs {
  std::string tracks;  // trajectories CSV (track/trajectory.h)
  std::string camera;  // scenario.json (startrail.scenario) or camera.json (startrail.camera)
  std::string out;     // corrected points CSV (correct/corrected_point.h)
  std::string rates;   // optional per-frame rates CSV
  double exposure_s = -1, line_time_s = -1;  // < 0: from the camera file
  std::string refine;                        // comma list of f, pp, k1
  std::string loss = "huber";
  bool quiet = false;
  KinematicOptions options;
};

// Adds the kinematic-specific options (all but tracks/--camera/--out) to a command.
void add_correct_kinematic_options(CLI::App& cmd, CorrectKinematicArgs& args);
// Reads, fits, writes both outputs together (or none); prints the summary unless quiet.
void run_correct_kinematic(const CorrectKinematicArgs& args);

// Camera and timing from a scenario.json or a camera.json:
//   {"format": "startrail.camera", "version": 1,
//    "camera": {focal_length_mm, pixel_pitch_mm, width, height, cx, cy, k1, k2, k3, p1, p2},
//    "exposure_s": 0.1, "line_time_s": 0}
// (the "camera" object as in scenario.json). Error naming the file for anything else.
void load_camera_and_timing(const std::string& path, CameraModel& camera, KinematicTiming& timing);

}  // namespace startrail::cli
