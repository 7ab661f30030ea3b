#pragma once
// Attitude from matched direction pairs: TRIAD (two vectors, for tests and a quick start),
// Davenport's q-method (eigenvector of the 4×4 K matrix) and QUEST (Shuster's Newton solve
// of the same characteristic equation), all minimising Wahba's loss
//   L(A) = ½ Σ w_i |b_i − A r_i|²,   w_i = 1 / σ_i²,
// with b_i the measured sensor-frame unit vector, r_i the reference (inertial) unit vector
// and σ_i the measurement's 1-σ angular uncertainty per axis (radians).
//
// Quaternion convention (DESIGN.md): Hamilton, scalar first, q maps inertial to sensor
// components: b = q * r (Eigen). Covariance: the attitude error is a small rotation δθ in the
// sensor frame, q_est = δq(δθ) ⊗ q_true (as geometry/rotation.h attitude_error()); its
// covariance for the QUEST measurement model (Shuster & Oh 1981) is
//   P = [Σ w_i (I − b_i b_iᵀ)]⁻¹   (rad², sensor axes),
// so σ_cross = √(P_xx + P_yy) is the RMS angle between the estimated and true boresights
// and σ_roll = √P_zz the RMS twist about the boresight.
//
// P is the a-priori covariance: right when the σ_i are. The a-posteriori one scales it by the
// fit's reduced χ², P_post = P · χ²/ν with χ² = 2L (the weighted squared residual angles,
// two components per star) and ν = 2n − 3 degrees of freedom: it follows the residuals when
// the σ_i are off by a common factor (or a point is wrong), at the price of its own scatter
// (χ²/ν has a relative σ of √(2/ν), 24 % for 20 stars), and is undefined for n = 2.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <vector>

namespace startrail {

struct DirectionPair {
  Eigen::Vector3d sensor;    // measured unit vector, sensor frame
  Eigen::Vector3d inertial;  // reference unit vector, inertial frame
  double sigma_rad = 1e-4;   // 1-σ angular uncertainty per axis, radians (> 0)
};

struct AttitudeEstimate {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();      // inertial → sensor, w ≥ 0
  Eigen::Matrix3d covariance_rad2 = Eigen::Matrix3d::Zero();  // sensor axes, rad²
  double loss = 0;                    // Wahba's loss ½ Σ w |b − A r|² at the solution (χ²/2)
  bool valid = false;                 // false for < 2 non-parallel pairs or a degenerate geometry
  int pairs = 0;                      // direction pairs used
  double sigma_cross_arcsec() const;  // √(P_xx + P_yy), arcsec
  double sigma_roll_arcsec() const;   // √P_zz, arcsec
  // χ²/ν = 2·loss / (2·pairs − 3); NaN for fewer than 2 pairs (ν ≤ 0 … 1: two pairs, ν = 1).
  double reduced_chi2() const;
  // A-posteriori covariance P · χ²/ν (rad², sensor axes); NaN where reduced_chi2() is.
  Eigen::Matrix3d covariance_posterior_rad2() const { return covariance_rad2 * reduced_chi2(); }
  double sigma_cross_posterior_arcsec() const;  // sigma_cross_arcsec() · √(χ²/ν)
  double sigma_roll_posterior_arcsec() const;   // sigma_roll_arcsec() · √(χ²/ν)
};

// TRIAD: the first pair is trusted exactly, the second fixes the rotation about it.
// Returns nullopt-like identity with valid=false when the vectors are (nearly) parallel.
AttitudeEstimate triad(const DirectionPair& first, const DirectionPair& second);
// Davenport's q-method (self-adjoint 4×4 eigen solve). Needs ≥ 2 non-parallel pairs.
AttitudeEstimate davenport_q(const std::vector<DirectionPair>& pairs);
// QUEST: Newton iteration on the characteristic polynomial from λ = Σ w; falls back to the
// q-method when the rotation is near 180° (the Gibbs vector's singularity) or Newton fails.
AttitudeEstimate quest(const std::vector<DirectionPair>& pairs);
// Same on raw arrays (no allocation), for the identification inner loops.
AttitudeEstimate quest(const DirectionPair* pairs, std::size_t count);

// Shuster covariance of the estimate above (rad², sensor axes); zero matrix if singular.
Eigen::Matrix3d attitude_covariance(const DirectionPair* pairs, std::size_t count);

}  // namespace startrail
