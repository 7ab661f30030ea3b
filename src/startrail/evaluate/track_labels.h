#pragma once
// Gives every star point of trajectories the identity (hip) of the truth star it matches, so
// that track/track_metrics.h can score purity and completeness against the truth.
#include <vector>

#include "startrail/evaluate/point_matching.h"
#include "startrail/track/trajectory.h"

namespace startrail {

// Copies of the trajectories whose points carry the matched truth star's hip (0: no truth
// star within the match radius, i.e. a false point).
std::vector<Trajectory> label_trajectories(const std::vector<Trajectory>& trajectories,
                                           const std::vector<TruthStar>& truth,
                                           const PointMatchOptions& options = {});

// Copies of the points with the matched hip (0 when unmatched), from a finished match.
std::vector<StarPoint> label_points(const std::vector<StarPoint>& points,
                                    const std::vector<TruthStar>& truth,
                                    const PointMatchReport& match);

// The truth itself as star points (one per true star image, hip set), at the
// exposure-averaged positions: the denominator of completeness when extraction misses
// should count too.
std::vector<StarPoint> truth_as_points(const std::vector<TruthStar>& truth);

}  // namespace startrail
