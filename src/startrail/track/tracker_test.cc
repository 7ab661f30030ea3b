#include "startrail/track/tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <tuple>

#include "startrail/core/error.h"
#include "startrail/track/motion_model.h"
#include "startrail/track/synthetic_field.h"
#include "startrail/track/track_metrics.h"

namespace startrail {
namespace {

StarPoint pt(int frame, double x, double y, long long hip) {
  StarPoint p;
  p.frame = frame;
  p.time_s = 0.1 * frame;
  p.x = x;
  p.y = y;
  p.hip = hip;
  return p;
}

// Each trajectory holds exactly one star; returns hip -> trajectory.
std::map<long long, const Trajectory*> by_star(const TrackResult& r) {
  std::map<long long, const Trajectory*> m;
  for (const auto& t : r.trajectories) {
    for (const auto& p : t.points) EXPECT_EQ(p.hip, t.points.front().hip) << "traj " << t.id;
    EXPECT_EQ(m.count(t.points.front().hip), 0u) << "star split";
    m[t.points.front().hip] = &t;
  }
  return m;
}

TEST(Tracker, TwoParallelStars) {
  std::vector<StarPoint> pts;
  for (int k = 0; k < 20; ++k) {
    pts.push_back(pt(k, 100 + 3.0 * k, 200 + 1.0 * k, 1));
    pts.push_back(pt(k, 100 + 3.0 * k, 212 + 1.0 * k, 2));  // 12 px apart, same motion
  }
  const TrackResult r = track_star_points(pts);
  ASSERT_EQ(r.trajectories.size(), 2u);
  auto m = by_star(r);
  ASSERT_EQ(m.size(), 2u);
  for (long long hip : {1, 2}) {
    const Trajectory& t = *m[hip];
    ASSERT_EQ(t.size(), 20u);
    for (int k = 0; k < 20; ++k) {
      EXPECT_EQ(t.points[k].frame, k);
      EXPECT_EQ(t.points[k].x, 100 + 3.0 * k);
    }
  }
  EXPECT_EQ(r.stats.points_assigned, 40u);
  EXPECT_EQ(r.stats.points_unassigned, 0u);
  EXPECT_EQ(r.stats.coasts, 0u);
  EXPECT_DOUBLE_EQ(r.stats.mean_length, 20.0);
}

TEST(Tracker, CrossingPairKeepsIdentities) {
  // A moves (+4, +2) px/frame, B (+4, −2); they meet exactly at frame 20 at (180, 300).
  std::vector<StarPoint> pts;
  for (int k = 0; k < 40; ++k) {
    pts.push_back(pt(k, 100 + 4.0 * k, 260 + 2.0 * k, 1));
    pts.push_back(pt(k, 100 + 4.0 * k, 340 - 2.0 * k, 2));
  }
  const TrackResult r = track_star_points(pts);
  ASSERT_EQ(r.trajectories.size(), 2u);
  auto m = by_star(r);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[1]->size(), 40u);
  EXPECT_EQ(m[2]->size(), 40u);
  // After the crossing each keeps its own direction of motion.
  EXPECT_DOUBLE_EQ(m[1]->points.back().y, 260 + 2.0 * 39);
  EXPECT_DOUBLE_EQ(m[2]->points.back().y, 340 - 2.0 * 39);
}

TEST(Tracker, CrossingPairWithOneBlendedFrame) {
  // Same, but at the crossing only one (blended) point is detected: one track coasts.
  std::vector<StarPoint> pts;
  for (int k = 0; k < 40; ++k) {
    pts.push_back(pt(k, 100 + 4.0 * k, 260 + 2.0 * k, 1));
    if (k != 20) pts.push_back(pt(k, 100 + 4.0 * k, 340 - 2.0 * k, 2));
  }
  const TrackResult r = track_star_points(pts);
  ASSERT_EQ(r.trajectories.size(), 2u);
  auto m = by_star(r);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[1]->size() + m[2]->size(), 79u);
  EXPECT_EQ(r.stats.coasts, 1u);
}

TEST(Tracker, MissedFrameIsCoasted) {
  std::vector<StarPoint> pts;
  for (int k = 0; k < 20; ++k) {
    if (k != 7) pts.push_back(pt(k, 50 + 2.0 * k, 50 + 1.0 * k, 1));
    if (k != 11 && k != 12) pts.push_back(pt(k, 500 + 2.0 * k, 400 + 1.0 * k, 2));
  }
  const TrackResult r = track_star_points(pts);
  ASSERT_EQ(r.trajectories.size(), 2u);
  auto m = by_star(r);
  EXPECT_EQ(m[1]->size(), 19u);
  EXPECT_EQ(m[1]->span(), 20);
  EXPECT_EQ(m[2]->size(), 18u);
  EXPECT_EQ(r.stats.coasts, 3u);
  // More consecutive misses than max_coast ends the track: two pieces.
  TrackOptions o;
  o.max_coast = 1;
  const TrackResult r2 = track_star_points(pts, o);
  EXPECT_EQ(r2.trajectories.size(), 3u);
}

TEST(Tracker, StarsLeavingAndEnteringAndAFalsePoint) {
  std::vector<StarPoint> pts;
  for (int k = 0; k < 20; ++k) {
    if (k < 10) pts.push_back(pt(k, 1000 + 3.0 * k, 300, 1));  // leaves at frame 10
    pts.push_back(pt(k, 300 + 3.0 * k, 300, 2));
    if (k >= 12) pts.push_back(pt(k, 3.0 * (k - 12), 700, 3));  // enters at frame 12
  }
  pts.push_back(pt(5, 600, 800, 0));  // a false point
  const TrackResult r = track_star_points(pts);
  ASSERT_EQ(r.trajectories.size(), 3u);
  // Ordered by first frame: 1 and 2 start at 0 (creation order), 3 at 12.
  EXPECT_EQ(r.trajectories[2].points.front().hip, 3);
  EXPECT_EQ(r.trajectories[2].id, 3);
  auto m = by_star(r);
  EXPECT_EQ(m[1]->size(), 10u);
  EXPECT_EQ(m[2]->size(), 20u);
  EXPECT_EQ(m[3]->size(), 8u);
  EXPECT_EQ(m[3]->first_frame(), 12);
  EXPECT_EQ(r.stats.points_unassigned, 1u);
  EXPECT_EQ(r.stats.tracks_confirmed, 3u);
}

TEST(Tracker, MinLengthDropsShortTracks) {
  std::vector<StarPoint> pts;
  for (int k = 0; k < 4; ++k) pts.push_back(pt(k, 10 + k, 10, 1));
  for (int k = 0; k < 12; ++k) pts.push_back(pt(k, 300 + k, 10, 2));
  TrackOptions o;
  o.min_length = 5;
  const TrackResult r = track_star_points(pts, o);
  ASSERT_EQ(r.trajectories.size(), 1u);
  EXPECT_EQ(r.stats.tracks_too_short, 1u);
  EXPECT_EQ(r.stats.points_unassigned, 4u);
}

TEST(Tracker, BadInputAndTooFewPoints) {
  std::vector<StarPoint> pts = {pt(0, 1, 1, 1), pt(1, 2, 2, 1), pt(2, 3, 3, 1)};
  const TrackResult few = track_star_points(pts);
  EXPECT_TRUE(few.trajectories.empty());
  ASSERT_EQ(few.warnings.size(), 1u);
  EXPECT_NE(few.warnings[0].find("too few"), std::string::npos);
  EXPECT_TRUE(track_star_points({}).trajectories.empty());

  auto nan_pts = pts;
  nan_pts[1].y = std::nan("");
  EXPECT_THROW(track_star_points(nan_pts), Error);
  auto back = pts;
  back[2].time_s = 0.05;  // frame 2 earlier than frame 1
  try {
    track_star_points(back);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("time must increase with frame"), std::string::npos);
  }
  TrackOptions bad;
  bad.gate_px = -1;
  EXPECT_THROW(track_star_points(pts, bad), Error);
  bad = {};
  bad.confirm_hits = 0;
  EXPECT_THROW(validate(bad), Error);
}

TEST(MotionModel, ExactLineAndParabola) {
  std::vector<StarPoint> s;
  for (int k = 0; k < 6; ++k) s.push_back(pt(k, 10 + 2.0 * k + 0.5 * k * k, 5 - 1.0 * k, 1));
  std::vector<const StarPoint*> p;
  for (const auto& q : s) p.push_back(&q);
  const auto ca = predict_track_motion(p, 0.6, 6, 2, 0.1);
  EXPECT_EQ(ca.degree, 2);
  EXPECT_NEAR(ca.position.x(), 10 + 12 + 18, 1e-9);
  EXPECT_NEAR(ca.position.y(), -1, 1e-9);
  // Constant velocity through the last 2 points only.
  const auto cv = predict_track_motion(p, 0.6, 2, 1, 0.1);
  // x(4) = 26, x(5) = 32.5: the line through them gives 39 at k = 6.
  EXPECT_NEAR(cv.position.x(), 39.0, 1e-9);
  EXPECT_GT(cv.sigma_px, 0.1);
}

TEST(MotionModel, GlobalAffineIgnoresOutliersAndVoteFindsShift) {
  std::vector<MotionSample> s;
  Eigen::Matrix2d j;
  j << 0.01, -0.02, 0.02, 0.01;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector2d p(50.0 * (i % 5), 40.0 * (i / 5) + 3);
    s.push_back({p, Eigen::Vector2d(30, -10) + j * (p - Eigen::Vector2d(100, 80))});
  }
  s.push_back({{10, 10}, {500, 500}});  // outlier
  const GlobalMotion g = fit_global_motion(s, 1.0);
  ASSERT_TRUE(g.valid);
  EXPECT_EQ(g.samples, 20);
  EXPECT_NEAR((g.velocity_at({100, 80}) - Eigen::Vector2d(30, -10)).norm(), 0, 1e-9);
  EXPECT_NEAR((g.jacobian - j).norm(), 0, 1e-9);

  std::vector<Eigen::Vector2d> a, b;
  for (int i = 0; i < 25; ++i) {
    a.emplace_back(37.0 * i, 500 + 211.0 * std::sin(i));
    b.push_back(a.back() + Eigen::Vector2d(-17.3, 8.2));
  }
  b.emplace_back(5, 5);
  const auto d = vote_translation(a, b, 60, 2.0, 5);
  ASSERT_TRUE(d.has_value());
  EXPECT_NEAR(d->x(), -17.3, 1e-9);
  EXPECT_NEAR(d->y(), 8.2, 1e-9);
}

// The scenario of the task: a rigidly rotating field of ~30 stars, 0.2 px noise, 5 % missed
// detections, ~2 false points per frame, stars entering and leaving, one crossing source.
TEST(Tracker, SyntheticRotatingFieldPurityAndCompleteness) {
  // (seed, centroid noise px, motion px/frame at the centre)
  const std::vector<std::tuple<std::uint64_t, double, double>> cases = {
      {1, 0.1, 3.0}, {2, 0.2, 3.0}, {3, 0.3, 3.0}, {4, 0.3, 8.0}};
  for (const auto& [seed, noise, step] : cases) {
    SyntheticFieldOptions so;
    so.seed = seed;
    so.noise_px = noise;
    so.step_px = step;
    const std::vector<StarPoint> pts = make_synthetic_field(so);
    TrackOptions o;
    const TrackResult r = track_star_points(pts, o);
    const TrackScore s = score_tracks(r.trajectories, pts, o.min_length);
    std::cout << "seed " << seed << " noise " << noise << " step " << step << ": points "
              << pts.size() << ", trajectories " << r.trajectories.size() << ", eligible stars "
              << s.eligible_stars << ", purity " << s.purity << ", completeness " << s.completeness
              << ", fragmented " << s.fragmented_stars << ", missed " << s.missed_stars
              << ", unassigned " << r.stats.points_unassigned << ", coasts " << r.stats.coasts
              << ", time " << r.stats.elapsed_s * 1e3 << " ms\n";
    EXPECT_GT(s.eligible_stars, 40u);  // stars came and went
    EXPECT_GT(s.purity, 0.99) << seed;
    EXPECT_GT(s.completeness, 0.95) << seed;
    // The crossing source has a trajectory of its own.
    bool crossing_found = false;
    for (const auto& t : r.trajectories) {
      std::size_t n = 0;
      for (const auto& p : t.points) n += p.hip == kCrossingHip;
      if (2 * n > t.size()) crossing_found = true;
    }
    EXPECT_TRUE(crossing_found) << seed;
    // Reproducible.
    const TrackResult r2 = track_star_points(pts, o);
    ASSERT_EQ(r2.trajectories.size(), r.trajectories.size());
    for (std::size_t k = 0; k < r.trajectories.size(); ++k)
      ASSERT_EQ(r2.trajectories[k].size(), r.trajectories[k].size());
  }
}

}  // namespace
}  // namespace startrail

namespace startrail {
namespace {

// Fast motion (25 px/frame, beyond the single-point gate of 20 px): only the whole-field
// motion prior (bootstrap vote, then the affine fit of confirmed tracks) links new tracks.
TEST(Tracker, GlobalMotionPriorLinksFastFields) {
  SyntheticFieldOptions so;
  so.seed = 5;
  so.frames = 60;
  so.step_px = 25.0;
  const std::vector<StarPoint> pts = make_synthetic_field(so);
  TrackOptions with;
  const TrackResult r = track_star_points(pts, with);
  const TrackScore s = score_tracks(r.trajectories, pts, with.min_length);
  EXPECT_GT(s.purity, 0.99);
  EXPECT_GT(s.completeness, 0.95);
  EXPECT_GT(r.stats.global_fits, 50u);
  EXPECT_GE(r.stats.global_votes, 1u);
  TrackOptions without;
  without.use_global_motion = false;
  const TrackResult r0 = track_star_points(pts, without);
  const TrackScore s0 = score_tracks(r0.trajectories, pts, without.min_length);
  EXPECT_LT(s0.completeness, 0.2);
}

}  // namespace
}  // namespace startrail
