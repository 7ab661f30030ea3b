#pragma once
// Tracking accuracy against truth identities (StarPoint::hip, 0 = false point).
//  purity       = 1 − (points of trajectories that are false (hip 0) or belong to another
//                 star than the trajectory's majority star) / (points in trajectories)
//  completeness = (points of each eligible star that lie in its own trajectory) / (points
//                 of the eligible stars in the input); a star is eligible when it has at
//                 least min_length points in the input, its own trajectory is the one that
//                 holds most of its points among those whose majority star it is.
#include <cstddef>
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/track/trajectory.h"

namespace startrail {

struct TrackScore {
  double purity = 1;
  double completeness = 1;
  std::size_t points_in_trajectories = 0;
  std::size_t wrong_points = 0;  // false or other-star points in trajectories
  std::size_t eligible_stars = 0;
  std::size_t eligible_points = 0;
  std::size_t correct_points = 0;
  std::size_t fragmented_stars = 0;  // eligible stars spread over > 1 trajectory
  std::size_t missed_stars = 0;      // eligible stars with no trajectory of their own
};

TrackScore score_tracks(const std::vector<Trajectory>& trajectories,
                        const std::vector<StarPoint>& truth_points, int min_length);

}  // namespace startrail
