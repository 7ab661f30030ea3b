#include "startrail/evaluate/point_matching.h"

#include <gtest/gtest.h>

#include <cmath>

#include "startrail/evaluate/tracking_metrics.h"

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

TEST(TrackingMetrics, PurityCompletenessFragmentation) {
  // Star 1: 6 points, split into trajectories 0 (4) and 1 (2). Star 2: 4 points in
  // trajectory 2, one of star 1's points wrongly in trajectory 2 too. One false point (star
  // 0) in trajectory 2, one point unassigned.
  std::vector<long long> traj = {0, 0, 0, 0, 1, 1, 2, 2, 2, 2, 2, 2, -1};
  std::vector<long long> star = {1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 1, 0, 2};
  // Counts: traj0 = {1:4}, traj1 = {1:1, 2:1} (tie → first, star 1), traj2 = {2:4, 1:1, 0:1}.
  TrackingMetrics m = evaluate_tracking(traj, star);
  EXPECT_EQ(m.trajectories, 3u);
  EXPECT_EQ(m.points_in_tracks, 11u);
  EXPECT_EQ(m.wrong_star_points, 2u);  // star 2's point in traj 1, star 1's point in traj 2
  EXPECT_EQ(m.false_points_in_tracks, 1u);
  EXPECT_NEAR(m.purity, 9.0 / 11.0, 1e-12);
  // Star 1 has 6 points, best trajectory holds 4; star 2 has 6 points (one unassigned), best 4.
  EXPECT_NEAR(m.completeness, 8.0 / 12.0, 1e-12);
  EXPECT_NEAR(m.trajectories_per_star, 1.5, 1e-12);
}

}  // namespace
}  // namespace startrail
