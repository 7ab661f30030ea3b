#pragma once
// The attitude and the focal length fitted together, in QUEST's measurement model.
//
// Why: the identifier refines the focal length from the matched stars (the field is known to
// a few %). The attitude fitted at that focal length is conditional on it, and so is QUEST's
// covariance P = [Σ w (I − b bᵀ)]⁻¹: an error δf moves every star radially by ρ·δf/f
// (ρ its distance from the principal point), which the attitude follows wherever the
// weights are lopsided. Measured (the paper sensor in a 2°/s slew, 8 seeds × 60 frames):
// in frame 45 Vega (V 0.03, 680 px from the centre, σ 0.003 px) shares the frame with stars
// of σ 0.07–0.5 px (median 0.26); the unweighted focal length of before was 0.39 px off
// (seed 1), which moves Vega radially by 0.09 px = 6.6″, and the attitude, pinned to Vega,
// was 6.1″ off with σ_cross 1.25″ (2–9″ over the seeds). With the focal length known the
// RMS error / predicted σ was 1.02 against 2.23. Both halves are fixed here: the focal
// length is the weighted (maximum-likelihood) estimate jointly with the attitude, and the
// attitude covariance is the marginal one over the focal length. Cross-boresight measured /
// predicted (mean ± SD over 8 seeds, tools/attitude_covariance_seeds.py): slew 2.23 ± 0.74 →
// 1.00 ± 0.19 (RMS error 0.77″ → 0.41″), the static `paper` case 1.03 ± 0.04 → 0.97 ± 0.03.
//
// Model: measured directions b_i(f) = the pixel's direction at focal length f (through
// the camera's distortion), reference directions r_i, weights w_i = 1/σ_i² (σ_i = pixel σ / f,
// as QUEST). With e_i = b_i − q·r_i, a small rotation δθ (sensor axes, q → δq(δθ) ⊗ q) and a
// focal change δf give e_i + [b_i]× δθ + g_i δf, g_i = ∂b_i/∂f (radians per pixel of focal
// length; tangential, ≈ ρ_i/f² towards the centre). The 4 × 4 normal matrix
//   F = Σ w_i J_iᵀ J_i,  J_i = [ [b_i]×  g_i ],
// has QUEST's information matrix as its attitude block; the Gauss–Newton step x = −F⁻¹ Σ w Jᵀe
// gives the joint minimum in one step from the QUEST attitude at f (the problem is linear to
// ≪ the noise here), and (F⁻¹) restricted to the attitude is the covariance marginal over f,
// = P + P·c·cᵀ·P / s with c = Σ w [b]×ᵀ g and s the focal length's Schur complement.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "startrail/attitude/estimation.h"
#include "startrail/geometry/camera.h"

namespace startrail {

struct FocalAttitudeStep {
  bool valid = false;         // false: fewer than 3 pairs or a singular normal matrix
  double delta_focal_px = 0;  // focal length change to the joint minimum, pixels
  Eigen::Vector3d delta_attitude_rad = Eigen::Vector3d::Zero();  // δθ of the same step
  Eigen::Matrix3d covariance_rad2 = Eigen::Matrix3d::Zero();     // attitude, marginal over f
  double sigma_focal_px = 0;  // √(F⁻¹)_ff, the focal length's a-priori σ, pixels
};

// `pairs`: the sensor directions measured with `camera` (its focal length is the f above),
// as StarIdentifier builds them; `q` the attitude to step from (QUEST's at that camera).
FocalAttitudeStep focal_attitude_step(const std::vector<DirectionPair>& pairs,
                                      const Eigen::Quaterniond& q, const CameraModel& camera);

}  // namespace startrail
