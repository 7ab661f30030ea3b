#pragma once
// A star point: one detected (or simulated) star image in one frame. This is the value type
// passed from extraction (or the simulator) to tracking, correction and attitude.
//
// Pixel convention (DESIGN.md): x right (columns), y down (rows), centre of the top-left
// pixel at (0, 0). Times in seconds from the data set's start (time_s), UTC.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/core/csv.h"

namespace startrail {

enum StarPointFlag : std::uint32_t {
  kFlagNone = 0,
  kFlagSaturated = 1u << 0,  // at least one pixel at the saturation level
  kFlagEdge = 1u << 1,       // the component touches the image border
  kFlagBlended = 1u << 2,    // more than one local maximum in the component
  kFlagStreak = 1u << 3,     // centroid from the streak (smeared star) fit
  kFlagFitFailed = 1u << 4,  // the requested fit failed; centroid is the centre of gravity
  kFlagSplit = 1u << 5,      // one of two stars split from one component (two-PSF fit)
  kFlagMerged = 1u << 6,     // several components merged: fragments of one streak
                             // (extract/streak_fragments.h)
  // On a structured background: the local background σ is > 3× the frame's median (a lit
  // foreground, glare, clouds; extract/extractor.h).
  kFlagRoughBackground = 1u << 7,
};

struct StarPoint {
  int frame = 0;        // frame index, 0-based
  double time_s = 0;    // frame time (mid-exposure), seconds
  double x = 0, y = 0;  // centroid, pixels
  double flux = 0;      // background-subtracted sum, ADU (or photons for simulated points)
  double peak = 0;      // highest background-subtracted pixel, ADU
  int pixels = 0;       // pixels in the connected component
  double sigma_xy = 0;  // 1-σ centroid uncertainty estimate per axis, pixels (0 = unknown)
  std::uint32_t flags = kFlagNone;
  // Streak fit results (0 when not fitted): length (px) and angle (rad, from +x toward +y).
  double streak_length = 0;
  double streak_angle = 0;
  // Identity if known (simulated truth or identification), 0 = unknown.
  long long hip = 0;
};

// CSV with header
//   frame,time_s,x,y,flux,peak,pixels,sigma_xy,flags,streak_length,streak_angle_deg,hip
// Reading needs only frame,time_s,x,y; other columns default as above. Throws Error naming
// file and line on malformed or non-finite values. Writing is atomic.
std::vector<StarPoint> read_star_points(const std::filesystem::path& path);
void write_star_points(const std::filesystem::path& path, const std::vector<StarPoint>& points);

// For files that embed star points among other columns (e.g. trajectories):
inline constexpr const char* kStarPointCsvColumns =
    "frame,time_s,x,y,flux,peak,pixels,sigma_xy,flags,streak_length,streak_angle_deg,hip";
// Where a table's star point columns are; frame,time_s,x,y required (Error if missing).
class StarPointColumns {
 public:
  explicit StarPointColumns(const CsvTable& table);
  // The star point of a row; Error naming file:line for bad or non-finite values.
  StarPoint read(const CsvTable& table, std::size_t row) const;

 private:
  std::size_t frame_, time_, x_, y_;
  long long flux_, peak_, pixels_, sigma_, flags_, length_, angle_, hip_;  // -1: absent
};
// Appends the fields of kStarPointCsvColumns for p (no newline).
void append_star_point_fields(std::string& out, const StarPoint& p);

}  // namespace startrail
