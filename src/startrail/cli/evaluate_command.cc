// `startrail evaluate points|tracks`: accuracy of star points and trajectories against the
// simulator's truth (truth_stars.csv).
#include <fmt/format.h>

#include <cstdio>
#include <memory>

#include "startrail/cli/commands.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/core/star_point.h"
#include "startrail/evaluate/point_matching.h"
#include "startrail/evaluate/tracking_metrics.h"

namespace startrail::cli {
namespace {

struct EvaluateArgs {
  std::string input;
  std::string truth;
  double radius = 3.0;
  int width = 0, height = 0;
  std::size_t min_points = 2;
};

void add_common(CLI::App* cmd, EvaluateArgs& a) {
  cmd->add_option("--truth", a.truth, "truth_stars.csv written by `startrail simulate`")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--radius", a.radius, "match radius, px")->capture_default_str();
  cmd->add_option("--width", a.width,
                  "image width, px, to leave out stars cut by the border (0: off)")
      ->capture_default_str();
  cmd->add_option("--height", a.height, "image height, px")->capture_default_str();
}

PointMatchOptions match_options(const EvaluateArgs& a) {
  if (!(a.radius > 0)) throw Error("--radius must be positive");
  PointMatchOptions o;
  o.match_radius_px = a.radius;
  o.image_width = a.width;
  o.image_height = a.height;
  return o;
}

}  // namespace

void add_evaluate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("evaluate",
                                 "Accuracy of star points / trajectories against simulated truth");
  cmd->require_subcommand(1);

  auto pa = std::make_shared<EvaluateArgs>();
  auto* points = cmd->add_subcommand(
      "points", "Centroid error, completeness and false detections of a points CSV");
  points->add_option("points", pa->input, "points.csv from `startrail extract`")
      ->required()
      ->check(CLI::ExistingFile);
  add_common(points, *pa);
  points->callback([pa] {
    auto det = read_star_points(pa->input);
    auto truth = read_truth_stars(pa->truth);
    PointMatchReport r = match_points_to_truth(det, truth, match_options(*pa));
    std::fputs(r.to_text().c_str(), stdout);
  });

  auto ta = std::make_shared<EvaluateArgs>();
  auto* tracks = cmd->add_subcommand("tracks", "Purity and completeness of a trajectories CSV");
  tracks->add_option("tracks", ta->input, "tracks.csv from `startrail track`")
      ->required()
      ->check(CLI::ExistingFile);
  add_common(tracks, *ta);
  tracks
      ->add_option("--min-points", ta->min_points,
                   "stars detected in fewer points are left out of completeness")
      ->capture_default_str();
  tracks->callback([ta] {
    CsvTable t = CsvTable::read(ta->input);
    const std::size_t c_traj = t.column("trajectory"), c_frame = t.column("frame"),
                      c_x = t.column("x"), c_y = t.column("y");
    std::vector<StarPoint> pts(t.rows());
    std::vector<long long> traj(t.rows());
    for (std::size_t r = 0; r < t.rows(); ++r) {
      traj[r] = t.integer(r, c_traj);
      pts[r].frame = static_cast<int>(t.integer(r, c_frame));
      pts[r].x = t.number(r, c_x);
      pts[r].y = t.number(r, c_y);
    }
    auto truth = read_truth_stars(ta->truth);
    PointMatchReport match = match_points_to_truth(pts, truth, match_options(*ta));
    std::vector<long long> star(pts.size(), 0);
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (match.truth_index[i] >= 0)
        star[i] = truth[static_cast<std::size_t>(match.truth_index[i])].hip;
    TrackingMetrics m = evaluate_tracking(traj, star, ta->min_points);
    std::fputs(
        fmt::format("points in trajectories {}, matched to truth {}\n", pts.size(), match.matched)
            .c_str(),
        stdout);
    std::fputs(m.to_text().c_str(), stdout);
  });
}

}  // namespace startrail::cli
