#include "startrail/track/track_metrics.h"

#include <map>

namespace startrail {

TrackScore score_tracks(const std::vector<Trajectory>& trajectories,
                        const std::vector<StarPoint>& truth_points, int min_length) {
  TrackScore s;
  std::map<long long, std::size_t> true_count;
  for (const auto& p : truth_points)
    if (p.hip != 0) ++true_count[p.hip];
  // Per trajectory: majority star; per star: points in trajectories where it is majority.
  std::map<long long, std::map<std::size_t, std::size_t>> star_in_own;  // hip -> traj -> n
  std::map<long long, std::size_t> star_traj_count;                     // hip -> #traj
  for (std::size_t k = 0; k < trajectories.size(); ++k) {
    std::map<long long, std::size_t> c;
    for (const auto& p : trajectories[k].points) ++c[p.hip];
    long long major = 0;
    std::size_t best = 0;
    for (const auto& [hip, n] : c)
      if (n > best) {
        best = n;
        major = hip;
      }
    for (const auto& [hip, n] : c)
      if (hip != 0) ++star_traj_count[hip];
    s.points_in_trajectories += trajectories[k].points.size();
    s.wrong_points += trajectories[k].points.size() - (major != 0 ? best : 0);
    if (major != 0) star_in_own[major][k] = best;
  }
  s.purity = s.points_in_trajectories > 0 ? 1.0 - static_cast<double>(s.wrong_points) /
                                                      static_cast<double>(s.points_in_trajectories)
                                          : 1.0;
  for (const auto& [hip, n] : true_count) {
    if (n < static_cast<std::size_t>(min_length)) continue;
    ++s.eligible_stars;
    s.eligible_points += n;
    std::size_t best = 0;
    auto it = star_in_own.find(hip);
    if (it != star_in_own.end())
      for (const auto& [k, m] : it->second) best = std::max(best, m);
    if (best == 0) ++s.missed_stars;
    s.correct_points += best;
    if (star_traj_count[hip] > 1) ++s.fragmented_stars;
  }
  s.completeness = s.eligible_points > 0 ? static_cast<double>(s.correct_points) /
                                               static_cast<double>(s.eligible_points)
                                         : 1.0;
  return s;
}

}  // namespace startrail
