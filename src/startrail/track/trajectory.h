#pragma once
// A trajectory: the star points of one star (or other moving source) over frames, as found
// by the tracker (tracker.h) or read from a file. This is what the ellipsoid-model and
// kinematic-model stages fit.
//
// File format (CSV with header, one star point per row, rows grouped by trajectory and
// sorted by frame within a trajectory):
//   trajectory,frame,time_s,x,y,flux,peak,pixels,sigma_xy,flags,streak_length,
//   streak_angle_deg,hip
// Columns after `trajectory` are those of a star point file (core/star_point.h): pixels with
// x right, y down, (0, 0) the centre of the top-left pixel; time in seconds; streak angle in
// degrees; hip 0 = unknown identity. Reading needs only trajectory,frame,time_s,x,y.
#include <filesystem>
#include <vector>

#include "startrail/core/star_point.h"

namespace startrail {

struct Trajectory {
  int id = 0;                     // 1-based, unique within a file
  std::vector<StarPoint> points;  // sorted by frame, at most one point per frame

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  int first_frame() const { return points.empty() ? 0 : points.front().frame; }
  int last_frame() const { return points.empty() ? 0 : points.back().frame; }
  // Frames spanned, first to last inclusive (>= size(); larger when frames were missed).
  int span() const { return points.empty() ? 0 : last_frame() - first_frame() + 1; }
};

// Reads a trajectory file. Rows of one trajectory need not be contiguous; each trajectory's
// points are sorted by frame. Throws Error naming file and line for a malformed or
// non-finite value, a negative frame, a trajectory id < 1, two points of one trajectory in
// the same frame, or time not increasing with frame within a trajectory.
// Trajectories are returned in order of id.
std::vector<Trajectory> read_trajectories(const std::filesystem::path& path);

// Writes trajectories (in the given order, points as stored) atomically: the file appears
// whole or not at all. Coordinates are written with 6 decimals (1e-6 px), time exactly.
void write_trajectories(const std::filesystem::path& path,
                        const std::vector<Trajectory>& trajectories);

}  // namespace startrail
