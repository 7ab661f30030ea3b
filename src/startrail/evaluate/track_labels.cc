#include "startrail/evaluate/track_labels.h"

namespace startrail {

std::vector<StarPoint> label_points(const std::vector<StarPoint>& points,
                                    const std::vector<TruthStar>& truth,
                                    const PointMatchReport& match) {
  std::vector<StarPoint> out = points;
  for (std::size_t i = 0; i < out.size(); ++i) {
    long long j = match.truth_index[i];
    out[i].hip = j >= 0 ? truth[static_cast<std::size_t>(j)].hip : 0;
  }
  return out;
}

std::vector<Trajectory> label_trajectories(const std::vector<Trajectory>& trajectories,
                                           const std::vector<TruthStar>& truth,
                                           const PointMatchOptions& options) {
  std::vector<StarPoint> all;
  for (const auto& t : trajectories) all.insert(all.end(), t.points.begin(), t.points.end());
  std::vector<StarPoint> labelled =
      label_points(all, truth, match_points_to_truth(all, truth, options));
  std::vector<Trajectory> out = trajectories;
  std::size_t k = 0;
  for (auto& t : out)
    for (auto& p : t.points) p.hip = labelled[k++].hip;
  return out;
}

std::vector<StarPoint> truth_as_points(const std::vector<TruthStar>& truth) {
  std::vector<StarPoint> out(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    out[i].frame = truth[i].frame;
    out[i].x = truth[i].x_avg;
    out[i].y = truth[i].y_avg;
    out[i].flux = truth[i].photons;
    out[i].hip = truth[i].hip;
  }
  return out;
}

}  // namespace startrail
