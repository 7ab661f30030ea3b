#include "startrail/attitude/focal_attitude.h"

#include <cmath>

#include "startrail/attitude/camera_refinement.h"

namespace startrail {

FocalAttitudeStep focal_attitude_step(const std::vector<DirectionPair>& pairs,
                                      const Eigen::Quaterniond& q, const CameraModel& camera) {
  FocalAttitudeStep out;
  if (pairs.size() < 3) return out;
  const double f = camera.focal_px();
  const bool distorted = camera.has_distortion();
  // F and the right-hand side from their blocks ([b]×ᵀ[b]× = I − b bᵀ for a unit b,
  // [b]×ᵀ v = v × b), without forming J: this runs for every pass of every frame.
  double sw = 0, fff = 0, rf = 0;
  Eigen::Matrix3d bb = Eigen::Matrix3d::Zero();
  Eigen::Vector3d ftf = Eigen::Vector3d::Zero(), rt = Eigen::Vector3d::Zero();
  const Eigen::Matrix3d R = q.normalized().toRotationMatrix();
  for (const DirectionPair& p : pairs) {
    const Eigen::Vector3d& b = p.sensor;
    if (!(b.z() > 0) || !(p.sigma_rad > 0)) continue;
    // ∂b/∂f: the pixel stays, so its distorted normalised offset u = (x − c)/f scales as
    // −u/f; through the distortion (∂u/∂ũ = D) the undistorted one moves by D⁻¹(−u/f).
    const Eigen::Vector2d ut(b.x() / b.z(), b.y() / b.z());
    Eigen::Vector2d dut = -ut / f;
    if (distorted) dut = distortion_jacobian(camera, ut).inverse() * (-camera.distort(ut) / f);
    const Eigen::Vector3d dv(dut.x(), dut.y(), 0.0);
    // |v| = 1 / b_z for v = (ũ, 1).
    const Eigen::Vector3d g = (dv - b * b.dot(dv)) * b.z();
    const double w = 1.0 / (p.sigma_rad * p.sigma_rad);
    const Eigen::Vector3d e = b - R * p.inertial;
    sw += w;
    bb.noalias() += w * b * b.transpose();
    ftf.noalias() += w * g.cross(b);
    fff += w * g.squaredNorm();
    rt.noalias() -= w * e.cross(b);
    rf -= w * g.dot(e);
  }
  Eigen::Matrix4d F;
  F.topLeftCorner<3, 3>() = sw * Eigen::Matrix3d::Identity() - bb;
  F.topRightCorner<3, 1>() = ftf;
  F.bottomLeftCorner<1, 3>() = ftf.transpose();
  F(3, 3) = fff;
  Eigen::Vector4d rhs;
  rhs << rt, rf;
  // Scale the focal column to the attitude's (radians per radian) before inverting: its
  // entries are ≈ 1/f² smaller.
  const Eigen::Vector4d s(1, 1, 1, f);
  const Eigen::Matrix4d Fs = s.asDiagonal() * F * s.asDiagonal();
  Eigen::FullPivLU<Eigen::Matrix4d> lu(Fs);
  if (!lu.isInvertible() || lu.rcond() < 1e-12) return out;
  const Eigen::Matrix4d Cs = lu.inverse();
  const Eigen::Matrix4d C = s.asDiagonal() * Cs * s.asDiagonal();
  const Eigen::Vector4d x = s.asDiagonal() * lu.solve(s.asDiagonal() * rhs);
  if (!x.allFinite() || !(C(3, 3) > 0)) return out;
  out.valid = true;
  out.delta_attitude_rad = x.head<3>();
  out.delta_focal_px = x(3);
  out.covariance_rad2 = C.topLeftCorner<3, 3>();
  out.sigma_focal_px = std::sqrt(C(3, 3));
  return out;
}

}  // namespace startrail
