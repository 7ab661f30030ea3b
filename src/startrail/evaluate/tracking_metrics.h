#pragma once
// Purity and completeness of trajectories against known star identities.
//
// Inputs are parallel arrays over star points: the trajectory each point was given to
// (−1: not in any trajectory) and the true star of the point (0: a false detection or
// unknown). Definitions:
//   - a trajectory's star is the majority true star of its points;
//   - purity = points whose true star equals their trajectory's star / points in trajectories
//     with a true star; a point of star A in B's trajectory is "given to the wrong star";
//   - completeness = Σ over stars of the points of the star in its best trajectory (the one
//     with most of them, among trajectories whose star it is) / Σ over stars of all points of
//     the star; stars with fewer than min_points points are left out. Fragmenting one star
//     into several trajectories therefore lowers completeness.
#include <cstddef>
#include <string>
#include <vector>

namespace startrail {

struct TrackingMetrics {
  std::size_t trajectories = 0;
  std::size_t stars = 0;             // true stars counted for completeness
  std::size_t points_in_tracks = 0;  // points with a trajectory and a true star
  std::size_t wrong_star_points = 0;
  std::size_t false_points_in_tracks = 0;  // false detections given to a trajectory
  double purity = 0;
  double completeness = 0;
  double trajectories_per_star = 0;  // fragmentation: trajectories whose star is S, averaged
  std::string to_text() const;
};

TrackingMetrics evaluate_tracking(const std::vector<long long>& trajectory_of_point,
                                  const std::vector<long long>& star_of_point,
                                  std::size_t min_points = 2);

}  // namespace startrail
