#pragma once
// Motion models used by the tracker (tracker.h) to predict where a star point appears next.
//
// 1. Per track: a least-squares polynomial in time (degree 1 = constant velocity, degree 2 =
//    constant acceleration) through the last few points, with the textbook prediction
//    variance of a regression, sigma² (1 + h), h = phi(t)^T (A^T A)^-1 phi(t).
// 2. The whole field: stars on a star sensor move nearly together (a rigid rotation of the
//    sensor moves every star along a small circle; over one frame the displacement field is
//    very close to affine in the image). GlobalMotion is a robust affine velocity field
//    v(x, y) = c + J (x - x0, y - y0), in px/s, fitted to the frame-to-frame steps of
//    confirmed tracks; it predicts tracks that are too short to have their own velocity.
// 3. Bootstrap: before any track is confirmed, vote_translation finds the common
//    displacement between two frames by voting over all point pairs (a 2-D histogram mode).
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "startrail/core/star_point.h"

namespace startrail {

struct MotionPrediction {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // px
  double sigma_px = 0;  // 1-σ per axis of (prediction − next measurement), px
  int degree = 0;       // polynomial degree actually used (0 = last position held)
};

// Predicts the position at time t from points (sorted by time, n >= 1) using at most
// `window` of the latest points and a polynomial of degree min(max_degree, usable) where a
// degree-d fit needs d + 2 points (so the residual can estimate the noise); one point gives
// degree 0. `noise_floor_px` is the smallest per-axis centroid noise assumed, px.
MotionPrediction predict_track_motion(const std::vector<const StarPoint*>& points, double t,
                                      int window, int max_degree, double noise_floor_px);

// One observed step of a star: position (midpoint of the step) and velocity, px and px/s.
struct MotionSample {
  Eigen::Vector2d position;
  Eigen::Vector2d velocity;
};

struct GlobalMotion {
  bool valid = false;
  int samples = 0;                                     // inlier samples of the last fit
  Eigen::Vector2d center = Eigen::Vector2d::Zero();    // x0, y0 (px)
  Eigen::Vector2d velocity = Eigen::Vector2d::Zero();  // c, px/s at the centre
  Eigen::Matrix2d jacobian = Eigen::Matrix2d::Zero();  // J, 1/s
  double rms_px_s = 0;                                 // RMS residual velocity of the inliers, px/s

  Eigen::Vector2d velocity_at(const Eigen::Vector2d& p) const {
    return velocity + jacobian * (p - center);
  }
};

// Robust fit: least squares, then up to three rounds of rejecting samples whose residual
// exceeds max(3 × 1.4826 × MAD, min_resid_px_s) and refitting. Affine with >= 6 samples,
// translation (component-wise median) with fewer; invalid with none.
GlobalMotion fit_global_motion(const std::vector<MotionSample>& samples, double min_resid_px_s);

// The displacement q − p (px) shared by most pairs (p in `from`, q in `to`) with
// |q − p| <= max_step_px: 2-D histogram with `cell_px` bins, best 3 × 3 block, refined by
// the median of the pairs in it. Returns nothing when fewer than `min_votes` pairs agree.
std::optional<Eigen::Vector2d> vote_translation(const std::vector<Eigen::Vector2d>& from,
                                                const std::vector<Eigen::Vector2d>& to,
                                                double max_step_px, double cell_px, int min_votes);

}  // namespace startrail
