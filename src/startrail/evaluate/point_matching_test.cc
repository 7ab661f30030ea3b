#include "startrail/evaluate/point_matching.h"
#include "startrail/evaluate/track_labels.h"
#include "startrail/track/track_metrics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace startrail {
namespace {

TruthStar star(int frame, long long hip, double vmag, double x, double y) {
  TruthStar t;
  t.frame = frame;
  t.hip = hip;
  t.vmag = vmag;
  t.x_avg = x;
  t.y_avg = y;
  t.x_mid = x + 1.0;  // mid-exposure 1 px to the right of the average
  t.y_mid = y;
  return t;
}

StarPoint point(int frame, double x, double y) {
  StarPoint p;
  p.frame = frame;
  p.x = x;
  p.y = y;
  return p;
}

TEST(PointMatching, HandCheckedErrorsCompletenessAndFalseDetections) {
  std::vector<TruthStar> truth = {star(0, 1, 3.5, 100, 100), star(0, 2, 5.8, 200, 200),
                                  star(1, 1, 3.5, 101, 100), star(1, 2, 5.8, 201, 200)};
  // Frame 0: both found, errors (0.3, 0.4) → 0.5 px and (0, 0) ; frame 1: star 2 missed,
  // one false detection far away.
  std::vector<StarPoint> det = {point(0, 100.3, 100.4), point(0, 200, 200), point(1, 101, 100),
                                point(1, 600, 600)};
  PointMatchReport r = match_points_to_truth(det, truth);
  EXPECT_EQ(r.frames, 2u);
  EXPECT_EQ(r.truth_stars, 4u);
  EXPECT_EQ(r.matched, 3u);
  EXPECT_EQ(r.false_detections, 1u);
  EXPECT_DOUBLE_EQ(r.completeness(), 0.75);
  EXPECT_NEAR(r.rms_avg_px, std::sqrt(0.25 / 3), 1e-12);
  EXPECT_NEAR(r.mean_dx_avg_px, 0.1, 1e-12);
  EXPECT_EQ(r.truth_index[3], -1);
  // Against mid-exposure truth every matched point is ~1 px off.
  EXPECT_GT(r.rms_mid_px, 0.8);
  // Magnitude bins: V 3.5 in (3, 4], V 5.8 in (5.5, 6].
  EXPECT_EQ(r.bins[1].truth, 2u);
  EXPECT_EQ(r.bins[1].detected, 2u);
  EXPECT_EQ(r.bins[4].truth, 2u);
  EXPECT_EQ(r.bins[4].detected, 1u);
}

TEST(PointMatching, OneToOneClosestFirst) {
  // Two detections near one star: the closer one matches, the other is false.
  std::vector<TruthStar> truth = {star(0, 7, 4, 50, 50)};
  std::vector<StarPoint> det = {point(0, 51.5, 50), point(0, 50.2, 50)};
  PointMatchReport r = match_points_to_truth(det, truth);
  EXPECT_EQ(r.truth_index[1], 0);
  EXPECT_EQ(r.truth_index[0], -1);
  EXPECT_EQ(r.false_detections, 1u);
}

TEST(PointMatching, BorderStarsLeftOutOfCompleteness) {
  std::vector<TruthStar> truth = {star(0, 1, 4, 1.0, 500), star(0, 2, 4, 500, 500)};
  PointMatchOptions o;
  o.image_width = 1024;
  o.image_height = 1024;
  PointMatchReport r = match_points_to_truth({point(0, 500, 500)}, truth, o);
  EXPECT_EQ(r.truth_stars, 1u);
  EXPECT_DOUBLE_EQ(r.completeness(), 1.0);
}

TEST(TrackLabels, ScoresTrajectoriesAgainstTruth) {
  // Two stars over 6 frames; the tracker's (here hand-made) trajectory 1 holds star 1 but
  // takes star 2's point in frame 5; trajectory 2 holds the rest of star 2.
  std::vector<TruthStar> truth;
  for (int f = 0; f < 6; ++f) {
    truth.push_back(star(f, 1, 4, 100 + 2.0 * f, 100));
    truth.push_back(star(f, 2, 4, 300 + 2.0 * f, 300));
  }
  Trajectory t1, t2;
  t1.id = 1;
  t2.id = 2;
  for (int f = 0; f < 5; ++f) t1.points.push_back(point(f, 100 + 2.0 * f + 0.1, 100));
  t1.points.push_back(point(5, 300 + 10.0, 300.2));  // star 2's image
  for (int f = 0; f < 5; ++f) t2.points.push_back(point(f, 300 + 2.0 * f, 299.9));
  auto labelled = label_trajectories({t1, t2}, truth);
  EXPECT_EQ(labelled[0].points[0].hip, 1);
  EXPECT_EQ(labelled[0].points[5].hip, 2);
  TrackScore s = score_tracks(labelled, truth_as_points(truth), 2);
  EXPECT_EQ(s.points_in_trajectories, 11u);
  EXPECT_EQ(s.wrong_points, 1u);
  EXPECT_NEAR(s.purity, 10.0 / 11.0, 1e-12);
  // Star 1: 5 of 6 true images in its trajectory (frame 5 missed); star 2: 5 of 6.
  EXPECT_NEAR(s.completeness, 10.0 / 12.0, 1e-12);
}

}  // namespace
}  // namespace startrail
