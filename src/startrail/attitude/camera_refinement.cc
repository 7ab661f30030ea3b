#include "startrail/attitude/camera_refinement.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {

CameraParameters parse_camera_parameters(std::string_view text) {
  CameraParameters p{false, false, false, false};
  if (text == "none") return p;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find('+', start), text.size());
    const std::string_view tok = text.substr(start, end - start);
    if (tok == "focal")
      p.focal = true;
    else if (tok == "center" || tok == "centre")
      p.center = true;
    else if (tok == "k1")
      p.k1 = true;
    else if (tok == "k2")
      p.k2 = true;
    else
      throw Error(fmt::format(
          "camera refinement '{}': unknown parameter '{}' (use none or focal, center, k1, k2 "
          "joined by '+', e.g. focal+center+k1)",
          text, tok));
    start = end + 1;
  }
  if (p.k2 && !p.k1) throw Error(fmt::format("camera refinement '{}': k2 needs k1", text));
  return p;
}

std::string to_string(const CameraParameters& p) {
  std::string s;
  auto add = [&](bool on, const char* name) {
    if (!on) return;
    if (!s.empty()) s += '+';
    s += name;
  };
  add(p.focal, "focal");
  add(p.center, "center");
  add(p.k1, "k1");
  add(p.k2, "k2");
  return s.empty() ? "none" : s;
}

Eigen::Matrix2d distortion_jacobian(const CameraModel& c, const Eigen::Vector2d& uv) {
  const double u = uv.x(), v = uv.y();
  const double r2 = u * u + v * v;
  const double radial = 1 + r2 * (c.k1 + r2 * (c.k2 + r2 * c.k3));
  const double D = 2 * c.k1 + r2 * (4 * c.k2 + 6 * c.k3 * r2);  // ∂radial/∂u = D·u
  Eigen::Matrix2d J;
  J(0, 0) = radial + D * u * u + 2 * c.p1 * v + 6 * c.p2 * u;
  J(0, 1) = D * u * v + 2 * c.p1 * u + 2 * c.p2 * v;
  J(1, 0) = D * u * v + 2 * c.p1 * u + 2 * c.p2 * v;
  J(1, 1) = radial + D * v * v + 6 * c.p1 * v + 2 * c.p2 * u;
  return J;
}

namespace {

enum class Param { kFocal, kCx, kCy, kK1, kK2 };

std::vector<Param> param_list(const CameraParameters& s) {
  std::vector<Param> p;
  if (s.focal) p.push_back(Param::kFocal);
  if (s.center) p.push_back(Param::kCx), p.push_back(Param::kCy);
  if (s.k1) p.push_back(Param::kK1);
  if (s.k2) p.push_back(Param::kK2);
  return p;
}

struct Fit {
  bool ok = false;
  bool degenerate = false;
  CameraModel cam;
  Eigen::Quaterniond q;
  std::vector<Param> params;
  Eigen::MatrixXd covariance;  // (3 + params)², attitude first; scaled by s²
  double rms_px = 0;
  double s2 = 1;
  int downweighted = 0;
  int iterations = 0;
};

double focal_of(const CameraModel& c) { return c.focal_px(); }
void set_focal(CameraModel& c, double f_px) { c.focal_length_mm = f_px * c.pixel_pitch_mm; }

// Residuals m − p (2n) and their Jacobian ∂p/∂x (2n × (3 + params)); false if a star is
// behind the camera.
bool residuals(const std::vector<CameraObservation>& obs, const CameraModel& cam,
               const Eigen::Quaterniond& q, const std::vector<Param>& params, Eigen::VectorXd& r,
               Eigen::MatrixXd* J) {
  const std::size_t n = obs.size();
  r.resize(static_cast<Eigen::Index>(2 * n));
  if (J) J->setZero(static_cast<Eigen::Index>(2 * n), static_cast<Eigen::Index>(3 + params.size()));
  const Eigen::Matrix3d R = q.toRotationMatrix();
  const double f = cam.focal_px();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d v = R * obs[i].inertial;
    if (!(v.z() > 1e-6)) return false;
    const Eigen::Vector2d uv(v.x() / v.z(), v.y() / v.z());
    const Eigen::Vector2d d = cam.distort(uv);
    const Eigen::Vector2d p(cam.principal_x() + f * d.x(), cam.principal_y() + f * d.y());
    const auto row = static_cast<Eigen::Index>(2 * i);
    r.segment<2>(row) = obs[i].pixel - p;
    if (!J) continue;
    Eigen::Matrix<double, 2, 3> dn_dv;
    dn_dv << 1 / v.z(), 0, -v.x() / (v.z() * v.z()), 0, 1 / v.z(), -v.y() / (v.z() * v.z());
    Eigen::Matrix3d minus_vx;  // ∂(δθ × v)/∂δθ = −[v]×
    minus_vx << 0, v.z(), -v.y(), -v.z(), 0, v.x(), v.y(), -v.x(), 0;
    J->block<2, 3>(row, 0) = f * distortion_jacobian(cam, uv) * dn_dv * minus_vx;
    const double r2 = uv.squaredNorm();
    for (std::size_t k = 0; k < params.size(); ++k) {
      const auto col = static_cast<Eigen::Index>(3 + k);
      switch (params[k]) {
        case Param::kFocal:
          J->block<2, 1>(row, col) = d;
          break;
        case Param::kCx:
          (*J)(row, col) = 1;
          break;
        case Param::kCy:
          (*J)(row + 1, col) = 1;
          break;
        case Param::kK1:
          J->block<2, 1>(row, col) = f * r2 * uv;
          break;
        case Param::kK2:
          J->block<2, 1>(row, col) = f * r2 * r2 * uv;
          break;
      }
    }
  }
  return true;
}

void apply_step(const Eigen::VectorXd& dx, const std::vector<Param>& params, CameraModel& cam,
                Eigen::Quaterniond& q) {
  q = (quaternion_from_rotation_vector(dx.head<3>()) * q).normalized();
  for (std::size_t k = 0; k < params.size(); ++k) {
    const double s = dx(static_cast<Eigen::Index>(3 + k));
    switch (params[k]) {
      case Param::kFocal:
        set_focal(cam, focal_of(cam) + s);
        break;
      case Param::kCx:
        cam.cx = cam.principal_x() + s;
        break;
      case Param::kCy:
        cam.cy = cam.principal_y() + s;
        break;
      case Param::kK1:
        cam.k1 += s;
        break;
      case Param::kK2:
        cam.k2 += s;
        break;
    }
  }
}

// Weighted cost Σ w |r|²/σ² (w per star).
double cost_of(const Eigen::VectorXd& r, const std::vector<double>& w,
               const std::vector<CameraObservation>& obs) {
  double c = 0;
  for (std::size_t i = 0; i < obs.size(); ++i)
    c += w[i] * r.segment<2>(static_cast<Eigen::Index>(2 * i)).squaredNorm() /
         (obs[i].sigma_px * obs[i].sigma_px);
  return c;
}

Fit fit_camera(const std::vector<CameraObservation>& obs, const CameraModel& start,
               const Eigen::Quaterniond& q0, const CameraParameters& set,
               const CameraRefinementOptions& o) {
  Fit fit;
  fit.cam = start;
  fit.q = q0;
  fit.params = param_list(set);
  const std::size_t n = obs.size();
  const auto np = static_cast<Eigen::Index>(3 + fit.params.size());
  if (2 * static_cast<Eigen::Index>(n) <= np) return fit;
  std::vector<double> w(n, 1.0);
  Eigen::VectorXd r, r_new;
  Eigen::MatrixXd J;
  auto normal = [&](Eigen::MatrixXd& N, Eigen::VectorXd& g) {
    N.setZero(np, np);
    g.setZero(np);
    for (std::size_t i = 0; i < n; ++i) {
      const auto row = static_cast<Eigen::Index>(2 * i);
      const double wi = w[i] / (obs[i].sigma_px * obs[i].sigma_px);
      const auto Ji = J.middleRows(row, 2);
      N.noalias() += wi * Ji.transpose() * Ji;
      g.noalias() += wi * Ji.transpose() * r.segment<2>(row);
    }
  };
  Eigen::MatrixXd N;
  Eigen::VectorXd g;
  for (int round = 0; round < 4; ++round) {
    if (!residuals(obs, fit.cam, fit.q, fit.params, r, &J)) return fit;
    double cost = cost_of(r, w, obs);
    double lambda = 1e-4;
    for (int it = 0; it < o.max_iterations; ++it) {
      normal(N, g);
      Eigen::MatrixXd A = N;
      for (Eigen::Index k = 0; k < np; ++k) A(k, k) += lambda * std::max(N(k, k), 1e-300);
      const Eigen::VectorXd dx = A.ldlt().solve(g);
      if (!dx.allFinite()) break;
      CameraModel cam = fit.cam;
      Eigen::Quaterniond q = fit.q;
      apply_step(dx, fit.params, cam, q);
      ++fit.iterations;
      if (residuals(obs, cam, q, fit.params, r_new, nullptr)) {
        const double c_new = cost_of(r_new, w, obs);
        if (c_new <= cost) {
          const bool small = cost - c_new <= 1e-12 * std::max(cost, 1e-300);
          fit.cam = cam, fit.q = q, cost = c_new;
          lambda = std::max(lambda / 10, 1e-12);
          residuals(obs, fit.cam, fit.q, fit.params, r, &J);
          if (small) break;
          continue;
        }
      }
      lambda *= 10;
      if (lambda > 1e12) break;
    }
    // Huber reweighting on the normalised residual lengths; the robust scale from their
    // median (for a 2-D Gaussian of unit σ per axis the median length is √(2 ln 2)).
    std::vector<double> e(n);
    for (std::size_t i = 0; i < n; ++i)
      e[i] = r.segment<2>(static_cast<Eigen::Index>(2 * i)).norm() / obs[i].sigma_px;
    std::vector<double> sorted = e;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(n / 2), sorted.end());
    const double scale = sorted[n / 2] / std::sqrt(2 * std::log(2.0));
    if (!(scale > 0)) break;
    const double thr = o.huber_k * scale;
    double change = 0;
    fit.downweighted = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double wi = e[i] <= thr ? 1.0 : thr / e[i];
      change = std::max(change, std::abs(wi - w[i]));
      w[i] = wi;
      if (wi < 1) ++fit.downweighted;
    }
    if (change < 1e-3) break;
  }
  if (!residuals(obs, fit.cam, fit.q, fit.params, r, &J)) return fit;
  normal(N, g);
  double sum2 = 0;
  for (std::size_t i = 0; i < n; ++i)
    sum2 += r.segment<2>(static_cast<Eigen::Index>(2 * i)).squaredNorm();
  fit.rms_px = std::sqrt(sum2 / static_cast<double>(n));
  // Variance factor from the stars at full weight (a down-weighted outlier would inflate it).
  double chi2_in = 0;
  Eigen::Index n_in = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (w[i] < 1) continue;
    chi2_in += r.segment<2>(static_cast<Eigen::Index>(2 * i)).squaredNorm() /
               (obs[i].sigma_px * obs[i].sigma_px);
    ++n_in;
  }
  fit.s2 = 2 * n_in > np ? chi2_in / static_cast<double>(2 * n_in - np) : 1.0;
  // Degeneracy on the scaled (correlation-like) normal matrix.
  Eigen::VectorXd dscale(np);
  for (Eigen::Index k = 0; k < np; ++k) dscale(k) = N(k, k) > 0 ? 1 / std::sqrt(N(k, k)) : 0;
  const Eigen::MatrixXd Ns = dscale.asDiagonal() * N * dscale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Ns);
  const double emax = es.eigenvalues().maxCoeff(), emin = es.eigenvalues().minCoeff();
  fit.degenerate = !(dscale.minCoeff() > 0) || !(emin > 1e-12 * emax);
  if (!fit.degenerate) {
    const Eigen::MatrixXd Ninv_s = es.eigenvectors() *
                                   es.eigenvalues().cwiseInverse().asDiagonal() *
                                   es.eigenvectors().transpose();
    fit.covariance = dscale.asDiagonal() * Ninv_s * dscale.asDiagonal() * fit.s2;
  }
  fit.ok = true;
  return fit;
}

// Normalised radius of the image corner farthest from the principal point.
double corner_radius(const CameraModel& c) {
  double rho = 0;
  for (double x : {-0.5, c.width - 0.5})
    for (double y : {-0.5, c.height - 0.5})
      rho = std::max(rho, std::hypot(x - c.principal_x(), y - c.principal_y()) / c.focal_px());
  return rho;
}

}  // namespace

CameraRefinementSummary refine_camera(const std::vector<CameraObservation>& obs,
                                      const CameraModel& start, const Eigen::Quaterniond& q,
                                      const CameraRefinementOptions& o) {
  CameraRefinementSummary s;
  s.requested = o.parameters;
  s.freed = CameraParameters{false, false, false, false};
  s.camera = start;
  s.q = q;
  s.stars = static_cast<int>(obs.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.sigma_focal_px = s.sigma_cx_px = s.sigma_cy_px = s.sigma_k1 = s.sigma_k2 = nan;
  s.center_attitude_correlation = nan;
  for (const auto& ob : obs)
    if (!ob.pixel.allFinite() || !ob.inertial.allFinite() || !(ob.sigma_px > 0)) {
      s.notes.push_back("observation with a non-finite position or σ ≤ 0: not refined");
      return s;
    }
  if (obs.size() < 3) {
    s.notes.push_back(fmt::format("{} stars: too few to refine", obs.size()));
    return s;
  }
  const int n = static_cast<int>(obs.size());
  const double f0 = start.focal_px();
  const double rho = corner_radius(start);
  // Counts and spread (guard 1).
  int outer = 0;
  int cells[9] = {};
  for (const auto& ob : obs) {
    const Eigen::Vector2d d(ob.pixel.x() - start.principal_x(), ob.pixel.y() - start.principal_y());
    if (d.norm() / f0 >= o.outer_radius_fraction * rho) ++outer;
    const int cx = std::clamp(static_cast<int>(3 * (ob.pixel.x() + 0.5) / start.width), 0, 2);
    const int cy = std::clamp(static_cast<int>(3 * (ob.pixel.y() + 0.5) / start.height), 0, 2);
    cells[3 * cy + cx] = 1;
  }
  const int occupied = static_cast<int>(std::count(cells, cells + 9, 1));
  CameraParameters set = o.parameters;
  if (set.k2 && (n < o.min_stars_k2 || outer < o.min_outer_stars)) {
    set.k2 = false;
    s.notes.push_back(
        fmt::format("k2 fixed: {} stars, {} beyond {:.0f} % of the corner radius "
                    "(need {} and {})",
                    n, outer, 100 * o.outer_radius_fraction, o.min_stars_k2, o.min_outer_stars));
  }
  if (set.center && (n < o.min_stars_center || occupied < o.min_occupied_cells)) {
    set.center = false;
    s.notes.push_back(
        fmt::format("principal point fixed: {} stars in {} of 9 image cells (need {} in {})", n,
                    occupied, o.min_stars_center, o.min_occupied_cells));
  }
  if (set.k1 && (n < o.min_stars_k1 || outer < o.min_outer_stars)) {
    set.k1 = set.k2 = false;
    s.notes.push_back(
        fmt::format("k1 fixed: {} stars, {} beyond {:.0f} % of the corner radius "
                    "(need {} and {})",
                    n, outer, 100 * o.outer_radius_fraction, o.min_stars_k1, o.min_outer_stars));
  }
  if (set.focal && n < o.min_stars_focal) {
    set.focal = false;
    s.notes.push_back(fmt::format("focal length fixed: {} stars (need {})", n, o.min_stars_focal));
  }
  // The focal-only (or attitude-only) fit: the "before" residual.
  const CameraParameters base_set{set.focal, false, false, false};
  const Fit base = fit_camera(obs, start, q, base_set, o);
  if (!base.ok) {
    s.notes.push_back("the focal-only fit failed (star behind the camera or too few stars)");
    return s;
  }
  s.rms_before_px = base.rms_px;
  // Drop order when a parameter is not supported: k2, principal point, k1, focal length.
  auto drop_one = [&](const std::string& why) {
    std::string what;
    if (set.k2)
      set.k2 = false, what = "k2";
    else if (set.center)
      set.center = false, what = "principal point";
    else if (set.k1)
      set.k1 = false, what = "k1";
    else
      set.focal = false, what = "focal length";
    s.notes.push_back(what + " fixed: " + why);
  };
  for (;;) {
    const Fit fit = set == base_set ? base : fit_camera(obs, start, q, set, o);
    s.iterations += fit.iterations;
    if (!fit.ok || fit.degenerate) {
      if (!set.any()) {
        s.notes.push_back("attitude-only fit degenerate");
        return s;
      }
      drop_one(fit.ok ? "degenerate normal matrix" : "fit failed");
      continue;
    }
    // σ as pixel displacements at the corner (guard 2), in drop order.
    const double f = fit.cam.focal_px();
    double sig[5] = {nan, nan, nan, nan, nan};
    for (std::size_t k = 0; k < fit.params.size(); ++k)
      sig[static_cast<int>(fit.params[k])] = std::sqrt(
          fit.covariance(static_cast<Eigen::Index>(3 + k), static_cast<Eigen::Index>(3 + k)));
    const double corner_k2 = sig[4] * f * std::pow(rho, 5);
    const double corner_c = std::max(sig[1], sig[2]);
    const double corner_k1 = sig[3] * f * std::pow(rho, 3);
    const double corner_f = sig[0] * rho;
    const double lim = o.max_corner_sigma_px;
    // A radial term is kept when its σ at the corner is small and it differs from the start
    // significantly; otherwise the reason it is dropped.
    auto radial_reason = [&](const char* name, double delta, double sigma, double corner) {
      if (!(corner <= lim))
        return fmt::format("σ {:.3g} = {:.2f} px at the corner > {:.2f} px", sigma, corner, lim);
      if (std::abs(delta) < o.min_significance * sigma)
        return fmt::format("{} − start = {:.3g} is {:.1f} σ (< {:.1f} σ: not significant)", name,
                           delta, std::abs(delta) / sigma, o.min_significance);
      return std::string();
    };
    if (set.k2) {
      const std::string why = radial_reason("k2", fit.cam.k2 - start.k2, sig[4], corner_k2);
      if (!why.empty()) {
        drop_one(why);
        continue;
      }
    }
    if (set.center && !(corner_c <= o.max_center_sigma_px)) {
      drop_one(fmt::format("σ {:.2f} px > {:.2f} px", corner_c, o.max_center_sigma_px));
      continue;
    }
    if (set.center) {
      // Mahalanobis distance of the shift from the start point (2 × 2 block).
      Eigen::Index ix = 0;
      for (std::size_t k = 0; k < fit.params.size(); ++k)
        if (fit.params[k] == Param::kCx) ix = static_cast<Eigen::Index>(3 + k);
      const Eigen::Matrix2d C = fit.covariance.block<2, 2>(ix, ix);
      const Eigen::Vector2d d(fit.cam.principal_x() - start.principal_x(),
                              fit.cam.principal_y() - start.principal_y());
      const double m = std::sqrt(d.dot(C.ldlt().solve(d)));
      if (!(m >= o.min_significance)) {
        drop_one(fmt::format("shift ({:.2f}, {:.2f}) px is {:.1f} σ (< {:.1f} σ: not significant)",
                             d.x(), d.y(), m, o.min_significance));
        continue;
      }
    }
    if (set.k1) {
      const std::string why = radial_reason("k1", fit.cam.k1 - start.k1, sig[3], corner_k1);
      if (!why.empty()) {
        drop_one(why);
        continue;
      }
    }
    if (set.focal && !(corner_f <= lim)) {
      drop_one(
          fmt::format("σ {:.3g} px = {:.2f} px at the corner > {:.2f} px", sig[0], corner_f, lim));
      continue;
    }
    // Physical sanity (guard 3).
    const CameraModel& c = fit.cam;
    std::string bad;
    if (std::abs(f / f0 - 1) > o.max_focal_change)
      bad = fmt::format("focal length {:.2f} px is {:.1f} % from the start", f, 100 * (f / f0 - 1));
    const double shift =
        std::hypot(c.principal_x() - start.principal_x(), c.principal_y() - start.principal_y());
    if (bad.empty() && shift > o.max_center_shift_fraction * std::min(start.width, start.height))
      bad = fmt::format("principal point moved {:.1f} px", shift);
    if (bad.empty() && (set.k1 || set.k2)) {
      // Radial map ρ(1 + k1ρ² + k2ρ⁴) monotonic up to the corner and within bounds there.
      const double rc = corner_radius(c);
      const double rad = 1 + rc * rc * (c.k1 + rc * rc * (c.k2 + rc * rc * c.k3));
      const double slope = 1 + rc * rc * (3 * c.k1 + rc * rc * (5 * c.k2 + 7 * c.k3 * rc * rc));
      if (std::abs(rad - 1) > o.max_distortion_fraction || !(slope > 0))
        bad = fmt::format("distortion {:.1f} % at the corner", 100 * (rad - 1));
    }
    if (!bad.empty()) {
      if (!set.any()) {
        s.notes.push_back("attitude-only fit not physical: " + bad);
        return s;
      }
      drop_one("result not physical (" + bad + ")");
      continue;
    }
    s.valid = true;
    s.freed = set;
    s.camera = fit.cam;
    s.q = fit.q;
    s.sigma_focal_px = sig[0];
    s.sigma_cx_px = sig[1];
    s.sigma_cy_px = sig[2];
    s.sigma_k1 = sig[3];
    s.sigma_k2 = sig[4];
    s.attitude_covariance_rad2 = fit.covariance.topLeftCorner<3, 3>();
    if (set.center) {
      double corr = 0;
      for (std::size_t k = 0; k < fit.params.size(); ++k) {
        if (fit.params[k] != Param::kCx && fit.params[k] != Param::kCy) continue;
        const auto kk = static_cast<Eigen::Index>(3 + k);
        for (Eigen::Index a = 0; a < 3; ++a)
          corr = std::max(corr, std::abs(fit.covariance(kk, a)) /
                                    std::sqrt(fit.covariance(kk, kk) * fit.covariance(a, a)));
      }
      s.center_attitude_correlation = corr;
    }
    s.rms_after_px = fit.rms_px;
    s.sigma_scale = std::sqrt(fit.s2);
    s.downweighted = fit.downweighted;
    return s;
  }
}

}  // namespace startrail
