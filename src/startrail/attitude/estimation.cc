#include "startrail/attitude/estimation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>

#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

// Shuster's quaternion [x; q4] (attitude matrix A = (q4² − |x|²)I + 2xxᵀ − 2q4[x×]) is the
// Hamilton quaternion (q4, −x) of the same matrix.
Eigen::Quaterniond from_shuster(const Eigen::Vector3d& x, double q4) {
  Eigen::Quaterniond q(q4, -x.x(), -x.y(), -x.z());
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;
  return q;
}

struct Profile {
  Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
  Eigen::Vector3d z = Eigen::Vector3d::Zero();
  double weight_sum = 0;
};

Profile profile_of(const DirectionPair* pairs, std::size_t n) {
  Profile p;
  for (std::size_t i = 0; i < n; ++i) {
    const double w = 1.0 / (pairs[i].sigma_rad * pairs[i].sigma_rad);
    p.B.noalias() += w * pairs[i].sensor * pairs[i].inertial.transpose();
    p.z += w * pairs[i].sensor.cross(pairs[i].inertial);
    p.weight_sum += w;
  }
  return p;
}

AttitudeEstimate finish(const DirectionPair* pairs, std::size_t n, const Eigen::Quaterniond& q) {
  AttitudeEstimate e;
  e.q = q;
  // Σw − λ cancels catastrophically for small σ; sum the residuals instead.
  const Eigen::Matrix3d A = q.toRotationMatrix();
  double loss = 0;
  for (std::size_t i = 0; i < n; ++i)
    loss += 0.5 * (pairs[i].sensor - A * pairs[i].inertial).squaredNorm() /
            (pairs[i].sigma_rad * pairs[i].sigma_rad);
  e.loss = loss;
  e.pairs = static_cast<int>(n);
  e.covariance_rad2 = attitude_covariance(pairs, n);
  e.valid = !e.covariance_rad2.isZero(0);
  return e;
}

}  // namespace

double AttitudeEstimate::sigma_cross_arcsec() const {
  return std::sqrt(std::max(0.0, covariance_rad2(0, 0) + covariance_rad2(1, 1))) * kRadToArcsec;
}
double AttitudeEstimate::sigma_roll_arcsec() const {
  return std::sqrt(std::max(0.0, covariance_rad2(2, 2))) * kRadToArcsec;
}
double AttitudeEstimate::reduced_chi2() const {
  const int dof = 2 * pairs - 3;
  if (pairs < 2 || dof <= 0) return std::numeric_limits<double>::quiet_NaN();
  return 2 * loss / dof;
}
double AttitudeEstimate::sigma_cross_posterior_arcsec() const {
  return sigma_cross_arcsec() * std::sqrt(reduced_chi2());
}
double AttitudeEstimate::sigma_roll_posterior_arcsec() const {
  return sigma_roll_arcsec() * std::sqrt(reduced_chi2());
}

Eigen::Matrix3d attitude_covariance(const DirectionPair* pairs, std::size_t n) {
  Eigen::Matrix3d F = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const double w = 1.0 / (pairs[i].sigma_rad * pairs[i].sigma_rad);
    const Eigen::Vector3d& b = pairs[i].sensor;
    F += w * (Eigen::Matrix3d::Identity() - b * b.transpose());
  }
  Eigen::FullPivLU<Eigen::Matrix3d> lu(F);
  // Two parallel vectors leave the rotation about them free: F is singular.
  if (lu.rank() < 3 || std::abs(F.determinant()) < 1e-12 * std::pow(F.trace(), 3))
    return Eigen::Matrix3d::Zero();
  return lu.inverse();
}

AttitudeEstimate triad(const DirectionPair& first, const DirectionPair& second) {
  AttitudeEstimate e;
  Eigen::Vector3d b1 = first.sensor.normalized(), r1 = first.inertial.normalized();
  Eigen::Vector3d bc = b1.cross(second.sensor.normalized());
  Eigen::Vector3d rc = r1.cross(second.inertial.normalized());
  if (bc.norm() < 1e-9 || rc.norm() < 1e-9) return e;
  bc.normalize();
  rc.normalize();
  Eigen::Matrix3d S, R;
  S << b1, bc, b1.cross(bc);
  R << r1, rc, r1.cross(rc);
  Eigen::Matrix3d A = S * R.transpose();  // inertial → sensor
  e.q = Eigen::Quaterniond(A).normalized();
  if (e.q.w() < 0) e.q.coeffs() *= -1;
  DirectionPair p[2] = {first, second};
  e.covariance_rad2 = attitude_covariance(p, 2);
  double loss = 0;
  for (const auto& d : p)
    loss += 0.5 * (d.sensor - e.q * d.inertial).squaredNorm() / (d.sigma_rad * d.sigma_rad);
  e.loss = loss;
  e.pairs = 2;
  e.valid = true;
  return e;
}

AttitudeEstimate davenport_q(const std::vector<DirectionPair>& pairs) {
  if (pairs.size() < 2) return {};
  Profile p = profile_of(pairs.data(), pairs.size());
  const Eigen::Matrix3d S = p.B + p.B.transpose();
  const double sigma = p.B.trace();
  Eigen::Matrix4d K;
  K.topLeftCorner<3, 3>() = S - sigma * Eigen::Matrix3d::Identity();
  K.topRightCorner<3, 1>() = p.z;
  K.bottomLeftCorner<1, 3>() = p.z.transpose();
  K(3, 3) = sigma;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(K);
  const Eigen::Vector4d v = eig.eigenvectors().col(3);  // largest eigenvalue last
  return finish(pairs.data(), pairs.size(), from_shuster(v.head<3>(), v(3)));
}

AttitudeEstimate quest(const std::vector<DirectionPair>& pairs) {
  return quest(pairs.data(), pairs.size());
}

AttitudeEstimate quest(const DirectionPair* pairs, std::size_t n) {
  if (n < 2) return {};
  Profile p = profile_of(pairs, n);
  const Eigen::Matrix3d S = p.B + p.B.transpose();
  const double sigma = p.B.trace();
  // κ = trace of the adjugate of S; Δ = det S.
  const double kappa = S(1, 1) * S(2, 2) - S(1, 2) * S(2, 1) + S(0, 0) * S(2, 2) -
                       S(0, 2) * S(2, 0) + S(0, 0) * S(1, 1) - S(0, 1) * S(1, 0);
  const double delta = S.determinant();
  const Eigen::Vector3d Sz = S * p.z;
  const double a = sigma * sigma - kappa;
  const double b = sigma * sigma + p.z.squaredNorm();
  const double c = delta + p.z.dot(Sz);
  const double d = Sz.squaredNorm();
  const double e0 = a * b + c * sigma - d;
  double lambda = p.weight_sum;
  for (int it = 0; it < 20; ++it) {
    const double l2 = lambda * lambda;
    const double f = l2 * l2 - (a + b) * l2 - c * lambda + e0;
    const double fp = 4 * l2 * lambda - 2 * (a + b) * lambda - c;
    if (fp == 0) break;
    const double step = f / fp;
    lambda -= step;
    if (std::abs(step) <= 1e-15 * p.weight_sum) break;
  }
  const double alpha = lambda * lambda - sigma * sigma + kappa;
  const double beta = lambda - sigma;
  const double gamma = (lambda + sigma) * alpha - delta;
  const Eigen::Vector3d x = alpha * p.z + beta * Sz + S * Sz;
  const double norm = std::sqrt(x.squaredNorm() + gamma * gamma);
  const double scale = std::pow(p.weight_sum, 3);
  // Near 180° rotations the scalar part vanishes and QUEST loses precision: use the q-method.
  if (!(norm > 1e-12 * scale) || !std::isfinite(norm) || std::abs(gamma) < 1e-3 * norm) {
    return davenport_q(std::vector<DirectionPair>(pairs, pairs + n));
  }
  return finish(pairs, n, from_shuster(x, gamma));
}

}  // namespace startrail
