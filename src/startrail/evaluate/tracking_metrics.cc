#include "startrail/evaluate/tracking_metrics.h"

#include <fmt/format.h>

#include <map>

#include "startrail/core/error.h"

namespace startrail {

TrackingMetrics evaluate_tracking(const std::vector<long long>& trajectory_of_point,
                                  const std::vector<long long>& star_of_point,
                                  std::size_t min_points) {
  if (trajectory_of_point.size() != star_of_point.size())
    throw Error("evaluate_tracking: trajectory and star arrays differ in length");
  // counts[trajectory][star]
  std::map<long long, std::map<long long, std::size_t>> counts;
  std::map<long long, std::size_t> star_points;
  TrackingMetrics m;
  for (std::size_t i = 0; i < star_of_point.size(); ++i) {
    long long t = trajectory_of_point[i], s = star_of_point[i];
    if (s != 0) star_points[s]++;
    if (t < 0) continue;
    counts[t][s]++;
  }
  m.trajectories = counts.size();
  std::map<long long, long long> star_of_traj;
  std::map<long long, std::size_t> best_for_star, trajs_for_star;
  for (const auto& [t, per_star] : counts) {
    long long best = 0;
    std::size_t best_n = 0;
    for (const auto& [s, n] : per_star) {
      if (s == 0) {
        m.false_points_in_tracks += n;
        continue;
      }
      m.points_in_tracks += n;
      if (n > best_n) {
        best_n = n;
        best = s;
      }
    }
    if (best == 0) continue;
    star_of_traj[t] = best;
    for (const auto& [s, n] : per_star)
      if (s != 0 && s != best) m.wrong_star_points += n;
    best_for_star[best] = std::max(best_for_star[best], best_n);
    trajs_for_star[best]++;
  }
  m.purity = m.points_in_tracks
                 ? double(m.points_in_tracks - m.wrong_star_points) / double(m.points_in_tracks)
                 : 0.0;
  std::size_t covered = 0, total = 0, traj_sum = 0;
  for (const auto& [s, n] : star_points) {
    if (n < min_points) continue;
    m.stars++;
    total += n;
    covered += best_for_star.count(s) ? best_for_star[s] : 0;
    traj_sum += trajs_for_star.count(s) ? trajs_for_star[s] : 0;
  }
  m.completeness = total ? double(covered) / double(total) : 0.0;
  m.trajectories_per_star = m.stars ? double(traj_sum) / double(m.stars) : 0.0;
  return m;
}

std::string TrackingMetrics::to_text() const {
  return fmt::format(
      "trajectories {} for {} stars ({:.2f} per star)\n"
      "purity {:.4f} ({} of {} points given to the wrong star; {} false points in tracks)\n"
      "completeness {:.4f}\n",
      trajectories, stars, trajectories_per_star, purity, wrong_star_points, points_in_tracks,
      false_points_in_tracks, completeness);
}

}  // namespace startrail
