// `startrail evaluate points|tracks`: accuracy of star points and trajectories against the
// simulator's truth (truth_stars.csv).
#include <fmt/format.h>

#include <cstdio>
#include <memory>

#include "startrail/cli/commands.h"
#include "startrail/cli/option_checks.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/star_point.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/evaluate/correction_evaluation.h"
#include "startrail/evaluate/point_matching.h"
#include "startrail/evaluate/track_labels.h"
#include "startrail/track/track_metrics.h"
#include "startrail/track/trajectory.h"

namespace startrail::cli {
namespace {

struct EvaluateArgs {
  std::string input;
  std::string truth;
  double radius = 3.0;
  int width = 0, height = 0;
  std::string points;
  int min_length = 5;
};

void add_common(CLI::App* cmd, EvaluateArgs& a) {
  cmd->add_option("--truth", a.truth, "truth_stars.csv written by `startrail simulate`")
      ->required();
  cmd->add_option("--radius", a.radius, "match radius, px")
      ->capture_default_str()
      ->check(above(0, 1000, "px"));
  cmd->add_option("--width", a.width,
                  "image width, px, to leave out stars cut by the border (0: off)")
      ->capture_default_str()
      ->check(whole_in_range(0, 1000000, "px"));
  cmd->add_option("--height", a.height, "image height, px (0: off)")
      ->capture_default_str()
      ->check(whole_in_range(0, 1000000, "px"));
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
  points->add_option("points", pa->input, "points.csv from `startrail extract`")->required();
  add_common(points, *pa);
  points->callback([pa] {
    auto det = read_star_points(pa->input);
    auto truth = read_truth_stars(pa->truth);
    PointMatchReport r = match_points_to_truth(det, truth, match_options(*pa));
    std::fputs(r.to_text().c_str(), stdout);
  });

  auto ta = std::make_shared<EvaluateArgs>();
  auto* tracks = cmd->add_subcommand("tracks", "Purity and completeness of a trajectories CSV");
  tracks->add_option("tracks", ta->input, "tracks.csv from `startrail track`")->required();
  add_common(tracks, *ta);
  tracks->add_option("--points", ta->points,
                     "points.csv the trajectories were made from: completeness against the "
                     "extracted points (default: against every true star image)");
  tracks
      ->add_option("--min-length", ta->min_length,
                   "stars with fewer points are left out of completeness")
      ->capture_default_str()
      ->check(whole_in_range(1, 1000000, "points"));
  tracks->callback([ta] {
    auto trajectories = read_trajectories(ta->input);
    auto truth = read_truth_stars(ta->truth);
    PointMatchOptions o = match_options(*ta);
    std::vector<StarPoint> reference;
    if (ta->points.empty()) {
      reference = truth_as_points(truth);
    } else {
      auto pts = read_star_points(ta->points);
      reference = label_points(pts, truth, match_points_to_truth(pts, truth, o));
    }
    TrackScore s =
        score_tracks(label_trajectories(trajectories, truth, o), reference, ta->min_length);
    std::fputs(fmt::format("trajectories {}, points in them {}\n"
                           "purity {:.5f} ({} points false or of another star)\n"
                           "completeness {:.5f} ({} of {} points of {} stars with >= {} points; "
                           "{} stars fragmented, {} missed)\n",
                           trajectories.size(), s.points_in_trajectories, s.purity, s.wrong_points,
                           s.completeness, s.correct_points, s.eligible_points, s.eligible_stars,
                           ta->min_length, s.fragmented_stars, s.missed_stars)
                   .c_str(),
               stdout);
  });

  auto ca = std::make_shared<EvaluateArgs>();
  auto ca_mid = std::make_shared<bool>(false);
  auto ca_json = std::make_shared<std::string>();
  auto* corrected = cmd->add_subcommand(
      "corrected",
      "Before/after errors of a corrected file (x,y vs x_corr,y_corr) against the truth, per "
      "status: RMS, along/across track, mean, MSE, the paper's metric");
  corrected->add_option("corrected", ca->input, "corrected.csv from `startrail correct`")
      ->required()
      ->check(CLI::ExistingFile);
  corrected->add_option("--truth", ca->truth, "truth_stars.csv written by `startrail simulate`")
      ->required()
      ->check(CLI::ExistingFile);
  corrected->add_option("--radius", ca->radius, "match radius, px")->capture_default_str();
  corrected->add_flag("--exposure-average", *ca_mid,
                      "compare with the exposure-averaged truth (x_avg, y_avg) instead of the "
                      "position at the frame time (x_mid, y_mid)");
  corrected->add_option("--json", *ca_json, "also write the statistics as JSON here");
  corrected->callback([ca, ca_mid, ca_json] {
    if (!(ca->radius > 0)) throw Error("--radius must be positive");
    const auto pts = read_corrected_points(ca->input);
    const auto truth = read_truth_stars(ca->truth);
    CorrectionEvaluationOptions o;
    o.match_radius_px = ca->radius;
    o.truth_at_exposure_average = *ca_mid;
    const CorrectionEvaluation e = evaluate_correction(pts, truth, o);
    if (!ca_json->empty()) {
      nlohmann::json j = e.to_json();
      j["format"] = "startrail.correction-evaluation";
      j["version"] = 1;
      AtomicFile f(*ca_json);
      f.stream() << j.dump(2) << "\n";
      f.commit();
    }
    std::fputs(e.to_text().c_str(), stdout);
  });
}

}  // namespace startrail::cli
