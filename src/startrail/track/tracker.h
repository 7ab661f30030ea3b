#pragma once
// Tracking: associate the star points of consecutive frames into trajectories.
//
// Per frame (frames in increasing order; gaps in the frame numbers count as missed frames):
//  1. Predict every live track at the frame's time:
//     - a track with >= 2 points: its own least-squares motion model (motion_model.h) over
//       the last `motion_window` points (constant velocity, or constant acceleration);
//       gate radius r = max(gate_px, gate_sigmas × σ_pred) + gate_growth_px × missed frames;
//     - a track with 1 point: last position + the global (whole-field) motion × Δt, with the
//       wider gate new_track_gate_px (+ growth). The global motion is a robust affine
//       velocity field fitted to the steps of the confirmed tracks of the previous frame; when
//       fewer than global_min_samples are available it is bootstrapped by voting for the
//       common displacement between the previous and this frame's points.
//     Every radius is capped at max_gate_px.
//  2. Gate: a (track, point) pair is allowed when |point − prediction| <= r; its cost is
//     (d / r)². Association is one-to-one and globally optimal for the frame (Hungarian
//     algorithm, assignment.h) in two passes: confirmed tracks first, then tentative tracks
//     on the points left; each remaining point starts a new tentative track. (Confirmed first
//     keeps false points and new tracks from taking a good track's point; the cost is that a
//     tentative track never wins a point a confirmed track can take.)
//  3. A tentative track is confirmed after confirm_hits points; it is dropped when it misses
//     more than max_tentative_coast frames before that. A confirmed track coasts (is kept
//     with no point) for up to max_coast consecutive frames, then ends.
//  4. Output: confirmed tracks with >= min_length points, ordered by first frame (then by
//     creation), ids 1, 2, ...
#include <string>
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/track/trajectory.h"

namespace startrail {

enum class MotionModel {
  kConstantVelocity,      // straight-line fit of the last points (default; stars on a
                          // slowly turning sensor move on nearly straight lines)
  kConstantAcceleration,  // quadratic fit (needs >= 4 points, else constant velocity)
};

struct TrackOptions {
  // Gate radius for tracks with >= 2 points, one frame ahead, px.
  double gate_px = 5.0;
  // The gate also covers this many σ of the prediction uncertainty.
  double gate_sigmas = 5.0;
  // Added to the gate radius for every frame missed since the track's last point, px.
  double gate_growth_px = 2.0;
  // Gate radius for a track with a single point (predicted by the global motion), px.
  double new_track_gate_px = 20.0;
  // Upper bound of every gate radius, px.
  double max_gate_px = 60.0;
  // Smallest per-axis centroid noise assumed by the motion model, px.
  double noise_floor_px = 0.3;
  // Points of a track used for its own motion model.
  int motion_window = 6;
  MotionModel motion_model = MotionModel::kConstantVelocity;
  // Points needed to confirm a tentative track (M).
  int confirm_hits = 3;
  // Consecutive frames a confirmed track may miss before it ends (K). Faint stars near the
  // detection limit drop out for several frames in a row (simulated 'paper' preset at
  // 20 dB: gaps up to 12 frames); 10 keeps them whole while the gate grows to 25 px.
  int max_coast = 10;
  // Consecutive frames a tentative track may miss before it is dropped.
  int max_tentative_coast = 1;
  // Shortest trajectory in the output, points.
  int min_length = 5;
  // Use the whole-field motion prior for single-point tracks (off: hold the last position).
  bool use_global_motion = true;
  // Confirmed-track steps needed for the affine global motion fit (fewer: voting bootstrap).
  int global_min_samples = 3;
  // Largest frame-to-frame displacement considered by the bootstrap vote, px.
  double max_step_px = 100.0;
};

struct TrackStats {
  std::size_t points_in = 0;          // star points given
  std::size_t frames = 0;             // distinct frames
  std::size_t points_assigned = 0;    // points in output trajectories
  std::size_t points_unassigned = 0;  // points_in − points_assigned
  std::size_t tracks_started = 0;     // tentative tracks created
  std::size_t tracks_confirmed = 0;   // tracks that reached confirm_hits
  std::size_t tracks_too_short = 0;   // confirmed but shorter than min_length
  std::size_t trajectories = 0;       // output trajectories
  double mean_length = 0;             // mean points per output trajectory
  std::size_t coasts = 0;             // frames missed inside output trajectories
  std::size_t global_fits = 0;        // frames predicted with the affine global motion
  std::size_t global_votes = 0;       // frames predicted with the bootstrap vote
  double elapsed_s = 0;               // wall time of track_star_points
};

struct TrackResult {
  std::vector<Trajectory> trajectories;
  TrackStats stats;
  std::vector<std::string> warnings;  // e.g. "too few points"
};

// Tracks the points (any order; sorted internally by frame, stably). Throws Error for a
// non-finite x, y or time_s, for time not increasing with frame (every point of a frame must
// be later than every point of the previous frame), and for invalid options. Fewer points
// than options.min_length give an empty result with a warning.
TrackResult track_star_points(const std::vector<StarPoint>& points,
                              const TrackOptions& options = {});

// Throws Error naming the first invalid option.
void validate(const TrackOptions& options);

}  // namespace startrail
