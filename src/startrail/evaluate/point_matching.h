#pragma once
// Star points against the simulator's truth: which detection is which star, how far off the
// centroids are, what was missed and what was invented.
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/evaluate/truth.h"

namespace startrail {

struct PointMatchOptions {
  // A detection matches a truth star of the same frame when within this distance (px) of
  // its exposure-averaged position. Default 3 px.
  double match_radius_px = 3.0;
  // Truth stars whose exposure-averaged position is closer than this to the image border
  // (px) are left out of completeness (their images are cut). Needs image size. Default 3.
  double border_margin_px = 3.0;
  int image_width = 0;  // 0: do not apply the border rule
  int image_height = 0;
  // Magnitude bins for completeness, upper edges (V). Default 3, 4, 5, 5.5, 6, 6.5, 7.
  std::vector<double> vmag_bins = {3.0, 4.0, 5.0, 5.5, 6.0, 6.5, 7.0};
};

struct MagnitudeBin {
  double vmag_max = 0;  // upper edge; the bin is (previous edge, vmag_max]
  std::size_t truth = 0;
  std::size_t detected = 0;
  double rms_error_px = std::numeric_limits<double>::quiet_NaN();  // radial, vs x_avg/y_avg
  double completeness() const { return truth ? double(detected) / double(truth) : 0.0; }
};

struct PointMatchReport {
  std::size_t frames = 0;
  std::size_t truth_stars = 0;       // truth entries counted (inside the border margin)
  std::size_t detections = 0;        // all detections
  std::size_t matched = 0;           // detections matched one-to-one to a truth star
  std::size_t false_detections = 0;  // detections with no truth star within the radius
  // Errors of matched detections, px: against the exposure-averaged position (what a
  // centroid measures) and against the mid-exposure position (what attitude needs).
  double rms_avg_px = 0, rms_x_avg_px = 0, rms_y_avg_px = 0;
  double mean_dx_avg_px = 0, mean_dy_avg_px = 0;
  double rms_mid_px = 0;
  double median_avg_px = 0, p95_avg_px = 0;
  std::vector<MagnitudeBin> bins;
  // Index into the truth vector for every detection, or -1 (false detection).
  std::vector<long long> truth_index;

  double completeness() const { return truth_stars ? double(matched) / double(truth_stars) : 0; }
  double false_per_frame() const { return frames ? double(false_detections) / double(frames) : 0; }
  std::string to_text() const;
};

// One-to-one matching per frame, closest pairs first.
PointMatchReport match_points_to_truth(const std::vector<StarPoint>& detections,
                                       const std::vector<TruthStar>& truth,
                                       const PointMatchOptions& options = {});

}  // namespace startrail
