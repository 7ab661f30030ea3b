#pragma once
// The kinematic (rigid-rotation) correction of dynamic imaging errors.
//
// Model. A star sensor is a rigid body: every star j is a fixed direction u_j and every
// frame sees all of them through the same attitude. Over a window of frames
//   v_ij(t) = R(t) · u_j,   R(t) = Exp(−φ(t)),   φ(t) = Σ_{k=1..K} c_k τ^k,
//   τ = (t − t_c) / h  (t_c the window's middle time, h its half-span, s),
// R(t) maps sensor components at t_c to sensor components at t (so R(t_c) = I: the gauge;
// the directions u_j are sensor components at t_c). K = 1 is a constant angular velocity
// ω = c_1 / h in the sensor frame; K = 2, 3 follow slow slews and drifts. The physical
// sensor-frame rate is ω(t) = J_l(−φ) φ'(t) (J_l the left Jacobian of SO(3)), exactly.
//
// Imaging. A centroid is the photon-weighted average of the star's path over its exposure,
// not the star's position at the frame time: with exposure T and a rolling shutter of line
// time L (row y exposed y·L later, as the simulator does), the fitted prediction is
//   p̄_ij = Σ_g w_g · project(R(t_i + d_ij + s_g) u_j),  d_ij = clamp(y_ij, 0, H−1)·L,
// with Gauss–Legendre nodes s_g, w_g over [−T/2, T/2] (3 nodes per sub-interval; exact for
// a path that is a polynomial of degree ≤ 5 in time over the sub-interval). The delay uses the
// measured row y_ij (a 0.1 px error in y changes the delay by 0.1·L: 2 µs at 20 µs lines).
// The corrected position is the one at the frame time, global-shutter equivalent:
//   p_ij = project(R(t_i) u_j)   (simulator truth: x_mid, y_mid).
// project() is the camera of geometry/camera.h (pinhole + Brown–Conrady distortion).
//
// Fit. All points of all trajectories of the window at once, each 2-D residual divided by the
// point's σ (StarPoint::sigma_xy, per axis; options.fallback_sigma_px when it is 0), with a
// robust loss on the squared σ-normalised residual norm (Huber by default) so a wrong
// association cannot pull the fit; a point whose normalised residual norm exceeds
// outlier_sigmas is counted as an outlier and left uncorrected (status no_candidate).
// Solver: Ceres (Levenberg–Marquardt, DENSE_SCHUR with the 2-parameter star directions
// eliminated first); one residual block per star (all its points: Ceres' per-block overhead
// exceeds a point's arithmetic), the robust loss still per point with Ceres' own corrector;
// the per-frame rotations are computed once per evaluation (an ceres::EvaluationCallback),
// the Jacobians analytically. Ceres is called through solver/least_squares.h, in a module
// loaded on the first fit (an Error then if it cannot be found), so that processes that fit
// nothing do not load it.
//
// Order of R(t). Fitted for K = min_rate_order.. max_rate_order (default 3..4) in turn (each
// warm-started from the previous), keeping the K with the lowest Bayesian information criterion
//   BIC = 2·cost + p·ln(n)   (cost: Ceres' robustified cost, ½Σρ(‖r‖²) — so 2·cost is the
//   χ² of the σ-normalised residuals for inliers; p free parameters, n residuals),
// stopping at the first K that does not lower it. Before solving K + 1 a score test (the χ²
// a Gauss–Newton step freeing the K + 1 coefficients would gain, from the K solution) must
// exceed the 3·ln(n) penalty, which saves the solve when it cannot pay.
//
// Uncertainty. The covariance of the parameters is the Gauss–Newton one, (JᵀWJ)⁻¹ with the
// robust weights W at the solution, computed by a Schur complement over the star directions
// (the same matrix ceres::Covariance would invert, built directly from the analytic
// Jacobian: cheaper). It is scaled by max(1, χ²/dof). σ of a corrected position (per axis,
// RMS of x and y like sigma_xy) and of ω propagate it linearly.
//
// Misfit. A window whose χ²/dof exceeds misfit_chi2, or a frame whose inlier χ² is too
// improbable (misfit_frame_p) or whose points are mostly outliers, is reported per frame
// (misfit = true) and its points get status model_misfit with x_corr = x: never silently
// "corrected".
//
// Windows. A long sequence is fitted in overlapping windows of window_frames frames that
// step by window_frames − overlap_frames; each frame takes its values from the window whose
// middle part it is in (the first and last windows also give their outer parts).
// KinematicStream does this at constant memory (it keeps one window of points);
// correct_kinematic() uses it, or fits everything at once when window_frames = 0. Where the
// rate model fits, the windowed result equals the single fit within its σ.
//
// Relative attitude per frame: q_rel with v_sensor(t_i) = q_rel * v_sensor(t_first),
// Hamilton scalar-first (DESIGN.md), t_first the first frame of the sequence; windows are
// chained through a frame of their overlap.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "startrail/correct/corrected_point.h"
#include "startrail/geometry/camera.h"
#include "startrail/track/trajectory.h"

namespace startrail {

// The sensor's timing, needed to model the exposure average.
struct KinematicTiming {
  double exposure_s = 0.1;   // integration time, s (≥ 0; 0 = instantaneous)
  double line_time_s = 0.0;  // rolling-shutter line time, s (≥ 0; 0 = global shutter)
};

struct KinematicOptions {
  enum class Loss { kNone, kHuber, kCauchy };
  // Polynomial order range of the rotation vector in time (1 = constant angular velocity,
  // 2 = a rate with a linear drift, 3 = and a curvature). From 3: the points cannot tell what
  // the rate can. An Earth-pointing sensor's rate drifts by ≈ 5e-4 over 4 min (orbit
  // eccentricity) and curves: BIC keeps order 1 (from 1) or 2 (from 2) on the points, but
  // the rate σ then misses the truth — paper preset without aberration, 20 seeds: RMS of
  // rate error/σ 2.78 with order 2, 1.02 with order 3 (order 4 never chosen).
  int min_rate_order = 3;
  int max_rate_order = 4;
  // Robust loss on ‖r‖² (r: σ-normalised 2-D residual) and its scale in σ.
  Loss loss = Loss::kHuber;
  double loss_scale_sigmas = 3.0;
  // A point whose ‖r‖ exceeds this is an outlier (counted, left uncorrected).
  double outlier_sigmas = 5.0;
  // σ per axis (px) for points without sigma_xy (sigma_xy = 0).
  double fallback_sigma_px = 0.5;
  // A window whose inlier χ²/dof exceeds misfit_chi2 is a misfit (all its frames). A frame
  // is one when its inlier χ² is improbable for its 2n degrees of freedom (chance below
  // misfit_frame_p: with 1e-6, 1 false alarm in 10⁶ frames; 28 for one point, 90 for 20
  // points of χ²/dof 2.2) or more than misfit_outlier_fraction of its points are outliers.
  double misfit_chi2 = 4.0;
  double misfit_frame_p = 1e-6;
  double misfit_outlier_fraction = 0.5;
  // Trajectories with fewer points than this in a window are not fitted (status not_fitted).
  int min_points_per_trajectory = 3;
  // Exposure quadrature: sub-intervals of 3 Gauss–Legendre nodes each (1 is enough for
  // smears of tens of pixels: the path is smooth).
  int exposure_subintervals = 1;
  // A point farther than this outside the camera's image (px) means the camera does not
  // match the data (Error).
  double image_margin_px = 5.0;
  // Optional camera refinement (weakly observable from relative motion alone: needs wide
  // motion; the principal point trades with the star directions).
  bool refine_focal_length = false;
  bool refine_principal_point = false;
  bool refine_radial_k1 = false;
  // Solver.
  int max_iterations = 50;
  double function_tolerance = 1e-6;  // Ceres: relative cost change to stop at
  // Windows (frames; 0 = one fit of everything). overlap_frames < window_frames.
  int window_frames = 0;
  int overlap_frames = 20;

  void validate() const;  // Error naming the field
};

// Ceres-style summary of one fit, or of all windows (sums / worst values).
struct KinematicSummary {
  int windows = 0;
  int iterations = 0;                       // Ceres iterations, all orders and windows
  double initial_cost = 0, final_cost = 0;  // ½Σρ(‖r‖²), summed over windows
  int points = 0;                           // fitted points
  int trajectories = 0;                     // fitted trajectories (sum over windows)
  int outliers = 0;                         // points with ‖r‖ > outlier_sigmas
  int not_fitted = 0;                       // points on too short trajectories
  int misfit_frames = 0;
  int rate_order = 0;          // chosen K (the largest over windows)
  double residual_rms_px = 0;  // inliers, per axis, exposure-averaged prediction − measured
  double chi2_per_dof = 0;     // inliers (the largest over windows)
  double time_s = 0;           // wall time of the fits
  std::string termination;     // Ceres' message of the last window
  std::string brief_report() const;
};

struct KinematicFrame {
  int frame = 0;
  double time_s = 0;
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();        // sensor frame, rad/s
  Eigen::Vector3d omega_sigma = Eigen::Vector3d::Zero();  // 1-σ per component, rad/s
  // v_sensor(t_i) = relative_attitude * v_sensor(t_first); Hamilton, scalar-first.
  Eigen::Quaterniond relative_attitude = Eigen::Quaterniond::Identity();
  int points = 0;  // points of this frame in the fit (inliers + outliers)
  int outliers = 0;
  double chi2_per_dof = 0;  // inliers of this frame
  bool misfit = false;
  int window = 0;  // index of the window the values come from
};

struct KinematicResult {
  std::vector<CorrectedPoint> points;  // grouped by trajectory, in input order
  std::vector<KinematicFrame> frames;  // in frame order
  KinematicSummary summary;
  CameraModel camera;  // the camera used (refined if asked; of the last window)
};

// Fits and corrects. Throws Error for bad input: non-finite values, times not increasing
// with frame (or one frame with two times), a point far outside the camera's image, fewer
// than 2 fittable trajectories in a window, invalid options/timing/camera.
KinematicResult correct_kinematic(const std::vector<Trajectory>& trajectories,
                                  const CameraModel& camera, const KinematicTiming& timing,
                                  const KinematicOptions& options = {});

// One point as the stream takes it.
struct TrackedPoint {
  int trajectory = 0;
  StarPoint point;
};

// Streaming windows at constant memory: feed frames in increasing order; results come out
// window by window (a frame's values are final once take_*() returns them).
class KinematicStream {
 public:
  // options.window_frames must be > 0 here.
  KinematicStream(const CameraModel& camera, const KinematicTiming& timing,
                  const KinematicOptions& options);
  ~KinematicStream();
  KinematicStream(const KinematicStream&) = delete;
  KinematicStream& operator=(const KinematicStream&) = delete;

  // All points of one frame (frame index and time from the points; `points` may be empty).
  void add_frame(int frame, double time_s, const std::vector<TrackedPoint>& points);
  // Fits what is left. No add_frame() after it.
  void finish();
  // Output so far, moved out (frame order; points in frame order).
  std::vector<CorrectedPoint> take_points();
  std::vector<KinematicFrame> take_frames();
  const KinematicSummary& summary() const;
  const CameraModel& camera() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace startrail
