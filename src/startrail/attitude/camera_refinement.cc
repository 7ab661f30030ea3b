#include "startrail/attitude/camera_refinement.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {

CameraParameters parse_camera_parameters(std::string_view text) {
  CameraParameters p{.focal = false};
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
    else if (tok == "k3")
      p.k3 = true;
    else if (tok == "tangential")
      p.tangential = true;
    else
      throw Error(fmt::format(
          "camera refinement '{}': unknown parameter '{}' (use none or focal, center, k1, k2, "
          "k3, tangential joined by '+', e.g. focal+center+k1)",
          text, tok));
    start = end + 1;
  }
  if (p.k2 && !p.k1) throw Error(fmt::format("camera refinement '{}': k2 needs k1", text));
  if (p.k3 && !p.k2) throw Error(fmt::format("camera refinement '{}': k3 needs k2", text));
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
  add(p.k3, "k3");
  add(p.tangential, "tangential");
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

enum class Param { kFocal, kCx, kCy, kK1, kK2, kK3, kP1, kP2 };
constexpr int kParamCount = 8;

std::vector<Param> param_list(const CameraParameters& s) {
  std::vector<Param> p;
  if (s.focal) p.push_back(Param::kFocal);
  if (s.center) p.push_back(Param::kCx), p.push_back(Param::kCy);
  if (s.k1) p.push_back(Param::kK1);
  if (s.k2) p.push_back(Param::kK2);
  if (s.k3) p.push_back(Param::kK3);
  if (s.tangential) p.push_back(Param::kP1), p.push_back(Param::kP2);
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
        case Param::kK3:
          J->block<2, 1>(row, col) = f * r2 * r2 * r2 * uv;
          break;
        case Param::kP1:
          J->block<2, 1>(row, col) =
              f * Eigen::Vector2d(2 * uv.x() * uv.y(), r2 + 2 * uv.y() * uv.y());
          break;
        case Param::kP2:
          J->block<2, 1>(row, col) =
              f * Eigen::Vector2d(r2 + 2 * uv.x() * uv.x(), 2 * uv.x() * uv.y());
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
      case Param::kK3:
        cam.k3 += s;
        break;
      case Param::kP1:
        cam.p1 += s;
        break;
      case Param::kP2:
        cam.p2 += s;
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

// ∂(u_d, v_d)/∂(p1, p2) at normalised (u, v): the tangential displacement is M · (p1, p2).
Eigen::Matrix2d tangential_matrix(double u, double v) {
  const double r2 = u * u + v * v;
  Eigen::Matrix2d M;
  M << 2 * u * v, r2 + 2 * u * u, r2 + 2 * v * v, 2 * u * v;
  return M;
}

// Normalised coordinates of the four image corners.
std::vector<Eigen::Vector2d> corners_of(const CameraModel& c) {
  std::vector<Eigen::Vector2d> out;
  for (double x : {-0.5, c.width - 0.5})
    for (double y : {-0.5, c.height - 0.5})
      out.emplace_back((x - c.principal_x()) / c.focal_px(), (y - c.principal_y()) / c.focal_px());
  return out;
}

// Largest 1-σ tangential displacement (px) at a corner, any direction, for the (p1, p2)
// covariance C: √λmax(f² M C Mᵀ), maximised over the corners.
double tangential_corner_sigma_px(const CameraModel& c, const Eigen::Matrix2d& C) {
  double worst = 0;
  for (const Eigen::Vector2d& k : corners_of(c)) {
    const Eigen::Matrix2d M = tangential_matrix(k.x(), k.y());
    const Eigen::Matrix2d S = M * C * M.transpose();
    worst = std::max(worst, Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S).eigenvalues()(1));
  }
  return c.focal_px() * std::sqrt(std::max(worst, 0.0));
}

// Largest tangential displacement at a corner relative to the corner's radius.
double tangential_corner_fraction(const CameraModel& c) {
  double worst = 0;
  for (const Eigen::Vector2d& k : corners_of(c))
    worst = std::max(
        worst, (tangential_matrix(k.x(), k.y()) * Eigen::Vector2d(c.p1, c.p2)).norm() / k.norm());
  return worst;
}

// The parameter groups, most fragile first: the order in which the guards test them and
// drop one when the fit is degenerate or unphysical.
enum class Group { kK3, kK2, kTangential, kCenter, kK1, kFocal };
constexpr Group kDropOrder[] = {Group::kK3,     Group::kK2, Group::kTangential,
                                Group::kCenter, Group::kK1, Group::kFocal};
const char* name_of(Group g) {
  switch (g) {
    case Group::kK3:
      return "k3";
    case Group::kK2:
      return "k2";
    case Group::kTangential:
      return "tangential distortion";
    case Group::kCenter:
      return "principal point";
    case Group::kK1:
      return "k1";
    case Group::kFocal:
      break;
  }
  return "focal length";
}
bool& flag_of(CameraParameters& p, Group g) {
  switch (g) {
    case Group::kK3:
      return p.k3;
    case Group::kK2:
      return p.k2;
    case Group::kTangential:
      return p.tangential;
    case Group::kCenter:
      return p.center;
    case Group::kK1:
      return p.k1;
    case Group::kFocal:
      break;
  }
  return p.focal;
}

std::vector<Param> params_of(Group g) {
  switch (g) {
    case Group::kK3:
      return {Param::kK3};
    case Group::kK2:
      return {Param::kK2};
    case Group::kTangential:
      return {Param::kP1, Param::kP2};
    case Group::kCenter:
      return {Param::kCx, Param::kCy};
    case Group::kK1:
      return {Param::kK1};
    case Group::kFocal:
      break;
  }
  return {Param::kFocal};
}

// Largest |correlation| between a parameter of group a and one of group b in the fit.
double group_correlation(const Fit& fit, Group a, Group b) {
  auto index = [&](Param p) -> Eigen::Index {
    for (std::size_t k = 0; k < fit.params.size(); ++k)
      if (fit.params[k] == p) return static_cast<Eigen::Index>(3 + k);
    return -1;
  };
  double r = 0;
  for (Param pa : params_of(a))
    for (Param pb : params_of(b)) {
      const Eigen::Index i = index(pa), j = index(pb);
      if (i < 0 || j < 0) continue;
      const auto& C = fit.covariance;
      r = std::max(r, std::abs(C(i, j)) / std::sqrt(C(i, i) * C(j, j)));
    }
  return r;
}

// Mahalanobis distance of d from 0 under the 2 × 2 covariance C.
double mahalanobis(const Eigen::Vector2d& d, const Eigen::Matrix2d& C) {
  return std::sqrt(d.dot(C.ldlt().solve(d)));
}

}  // namespace

CameraRefinementSummary refine_camera(const std::vector<CameraObservation>& obs,
                                      const CameraModel& start, const Eigen::Quaterniond& q,
                                      const CameraRefinementOptions& o) {
  CameraRefinementSummary s;
  s.requested = o.parameters;
  s.freed = CameraParameters{.focal = false};
  s.camera = start;
  s.q = q;
  s.stars = static_cast<int>(obs.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.sigma_focal_px = s.sigma_cx_px = s.sigma_cy_px = s.sigma_k1 = s.sigma_k2 = nan;
  s.sigma_k3 = s.sigma_p1 = s.sigma_p2 = nan;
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
  int cells[9] = {}, quadrants[4] = {};
  for (const auto& ob : obs) {
    const Eigen::Vector2d d(ob.pixel.x() - start.principal_x(), ob.pixel.y() - start.principal_y());
    if (d.norm() / f0 >= o.outer_radius_fraction * rho) {
      ++outer;
      quadrants[2 * int(d.y() >= 0) + int(d.x() >= 0)] = 1;
    }
    const int cx = std::clamp(static_cast<int>(3 * (ob.pixel.x() + 0.5) / start.width), 0, 2);
    const int cy = std::clamp(static_cast<int>(3 * (ob.pixel.y() + 0.5) / start.height), 0, 2);
    cells[3 * cy + cx] = 1;
  }
  const int occupied = static_cast<int>(std::count(cells, cells + 9, 1));
  const int outer_quadrants = static_cast<int>(std::count(quadrants, quadrants + 4, 1));
  CameraParameters set = o.parameters;
  auto outer_note = [&](const char* what, int need_stars, int need_outer) {
    s.notes.push_back(
        fmt::format("{} fixed: {} stars, {} beyond {:.0f} % of the corner radius (need {} and {})",
                    what, n, outer, 100 * o.outer_radius_fraction, need_stars, need_outer));
  };
  if (set.k3 && (n < o.min_stars_k3 || outer < o.min_outer_stars_k3)) {
    set.k3 = false;
    outer_note("k3", o.min_stars_k3, o.min_outer_stars_k3);
  }
  if (set.k2 && (n < o.min_stars_k2 || outer < o.min_outer_stars)) {
    set.k2 = false;
    outer_note("k2", o.min_stars_k2, o.min_outer_stars);
    if (set.k3) set.k3 = false, s.notes.push_back("k3 fixed: needs k2");
  }
  if (set.tangential && (n < o.min_stars_tangential || outer < o.min_outer_stars ||
                         outer_quadrants < o.min_outer_quadrants_tangential)) {
    set.tangential = false;
    s.notes.push_back(fmt::format(
        "tangential distortion fixed: {} stars, {} beyond {:.0f} % of the corner radius in {} of "
        "4 quadrants (need {}, {} in {})",
        n, outer, 100 * o.outer_radius_fraction, outer_quadrants, o.min_stars_tangential,
        o.min_outer_stars, o.min_outer_quadrants_tangential));
  }
  if (set.center && (n < o.min_stars_center || occupied < o.min_occupied_cells)) {
    set.center = false;
    s.notes.push_back(
        fmt::format("principal point fixed: {} stars in {} of 9 image cells (need {} in {})", n,
                    occupied, o.min_stars_center, o.min_occupied_cells));
  }
  if (set.k1 && (n < o.min_stars_k1 || outer < o.min_outer_stars)) {
    set.k1 = false;
    outer_note("k1", o.min_stars_k1, o.min_outer_stars);
  }
  if (!set.k1 && set.k2) set.k2 = false, s.notes.push_back("k2 fixed: needs k1");
  if (!set.k2 && set.k3) set.k3 = false, s.notes.push_back("k3 fixed: needs k2");
  if (set.focal && n < o.min_stars_focal) {
    set.focal = false;
    s.notes.push_back(fmt::format("focal length fixed: {} stars (need {})", n, o.min_stars_focal));
  }
  // The focal-only (or attitude-only) fit: the "before" residual.
  const CameraParameters base_set{.focal = set.focal};
  const Fit base = fit_camera(obs, start, q, base_set, o);
  if (!base.ok) {
    s.notes.push_back("the focal-only fit failed (star behind the camera or too few stars)");
    return s;
  }
  s.rms_before_px = base.rms_px;
  // A parameter that fails its check is dropped, with those that need it (k2 needs k1, k3
  // needs k2); a degenerate or unphysical fit drops the most fragile one.
  auto drop = [&](Group g, const std::string& why) {
    flag_of(set, g) = false;
    s.notes.push_back(std::string(name_of(g)) + " fixed: " + why);
    if (!set.k1 && set.k2) set.k2 = false, s.notes.push_back("k2 fixed: needs k1");
    if (!set.k2 && set.k3) set.k3 = false, s.notes.push_back("k3 fixed: needs k2");
  };
  auto drop_most_fragile = [&](const std::string& why) {
    for (Group g : kDropOrder)
      if (flag_of(set, g)) return drop(g, why);
  };
  for (;;) {
    const Fit fit = set == base_set ? base : fit_camera(obs, start, q, set, o);
    s.iterations += fit.iterations;
    if (!fit.ok || fit.degenerate) {
      if (!set.any()) {
        s.notes.push_back("attitude-only fit degenerate");
        return s;
      }
      drop_most_fragile(fit.ok ? "degenerate normal matrix" : "fit failed");
      continue;
    }
    // σ (guard 2): focal length and distortion as pixel displacements at the corner.
    const double f = fit.cam.focal_px();
    double sig[kParamCount];
    std::fill(sig, sig + kParamCount, nan);
    Eigen::Index col[kParamCount] = {};
    for (std::size_t k = 0; k < fit.params.size(); ++k) {
      const auto kk = static_cast<Eigen::Index>(3 + k);
      sig[static_cast<int>(fit.params[k])] = std::sqrt(fit.covariance(kk, kk));
      col[static_cast<int>(fit.params[k])] = kk;
    }
    auto sigma_of = [&](Param p) { return sig[static_cast<int>(p)]; };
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
    // A pair (principal point, tangential) is kept when it differs from the start by ≥
    // min_significance in Mahalanobis distance.
    auto pair_reason = [&](Param first, const Eigen::Vector2d& d, const char* unit) {
      const Eigen::Index i = col[static_cast<int>(first)];
      const double m = mahalanobis(d, fit.covariance.block<2, 2>(i, i));
      if (m >= o.min_significance) return std::string();
      return fmt::format("shift ({:.3g}, {:.3g}){} is {:.1f} σ (< {:.1f} σ: not significant)",
                         d.x(), d.y(), unit, m, o.min_significance);
    };
    std::string why;
    Group failed = Group::kFocal;
    auto check = [&](Group g, bool on, const std::function<std::string()>& reason) {
      if (!why.empty() || !on) return;
      why = reason();
      failed = g;
    };
    check(Group::kK3, set.k3, [&] {
      return radial_reason("k3", fit.cam.k3 - start.k3, sigma_of(Param::kK3),
                           sigma_of(Param::kK3) * f * std::pow(rho, 7));
    });
    check(Group::kK2, set.k2, [&] {
      return radial_reason("k2", fit.cam.k2 - start.k2, sigma_of(Param::kK2),
                           sigma_of(Param::kK2) * f * std::pow(rho, 5));
    });
    check(Group::kTangential, set.tangential, [&] {
      const Eigen::Index i = col[static_cast<int>(Param::kP1)];
      const double corner = tangential_corner_sigma_px(fit.cam, fit.covariance.block<2, 2>(i, i));
      if (!(corner <= lim))
        return fmt::format("σ (p1, p2) = ({:.2g}, {:.2g}) = {:.2f} px at the corner > {:.2f} px",
                           sigma_of(Param::kP1), sigma_of(Param::kP2), corner, lim);
      return pair_reason(Param::kP1, {fit.cam.p1 - start.p1, fit.cam.p2 - start.p2}, "");
    });
    check(Group::kCenter, set.center, [&] {
      const double corner_c = std::max(sigma_of(Param::kCx), sigma_of(Param::kCy));
      if (!(corner_c <= o.max_center_sigma_px))
        return fmt::format("σ {:.2f} px > {:.2f} px", corner_c, o.max_center_sigma_px);
      return pair_reason(Param::kCx,
                         {fit.cam.principal_x() - start.principal_x(),
                          fit.cam.principal_y() - start.principal_y()},
                         " px");
    });
    check(Group::kK1, set.k1, [&] {
      return radial_reason("k1", fit.cam.k1 - start.k1, sigma_of(Param::kK1),
                           sigma_of(Param::kK1) * f * std::pow(rho, 3));
    });
    check(Group::kFocal, set.focal, [&] {
      const double corner_f = sigma_of(Param::kFocal) * rho;
      if (corner_f <= lim) return std::string();
      return fmt::format("σ {:.3g} px = {:.2f} px at the corner > {:.2f} px",
                         sigma_of(Param::kFocal), corner_f, lim);
    });
    if (!why.empty()) {
      // A parameter may fail only because a more fragile one, strongly correlated with it,
      // takes its signal (on a narrow field the decentring pattern ≈ a principal-point shift
      // under k1): that one goes first.
      for (Group h : kDropOrder) {
        if (h == failed) break;
        if (!flag_of(set, h)) continue;
        const double r = group_correlation(fit, failed, h);
        if (r >= o.fragile_correlation) {
          drop(h, fmt::format("correlated {:.2f} with the {}, which is not supported ({})", r,
                              name_of(failed), why));
          why.clear();
          break;
        }
      }
      if (!why.empty()) drop(failed, why);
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
    if (bad.empty() && (set.k1 || set.k2 || set.k3)) {
      // Radial map ρ(1 + k1ρ² + k2ρ⁴ + k3ρ⁶) monotonic up to the corner and within bounds.
      const double rc = corner_radius(c);
      const double rad = 1 + rc * rc * (c.k1 + rc * rc * (c.k2 + rc * rc * c.k3));
      const double slope = 1 + rc * rc * (3 * c.k1 + rc * rc * (5 * c.k2 + 7 * c.k3 * rc * rc));
      if (std::abs(rad - 1) > o.max_distortion_fraction || !(slope > 0))
        bad = fmt::format("distortion {:.1f} % at the corner", 100 * (rad - 1));
    }
    if (bad.empty() && set.tangential) {
      const double t = tangential_corner_fraction(c);
      if (!(t <= o.max_distortion_fraction))
        bad = fmt::format("tangential distortion {:.1f} % of the radius at a corner", 100 * t);
    }
    if (!bad.empty()) {
      if (!set.any()) {
        s.notes.push_back("attitude-only fit not physical: " + bad);
        return s;
      }
      drop_most_fragile("result not physical (" + bad + ")");
      continue;
    }
    s.valid = true;
    s.freed = set;
    s.camera = fit.cam;
    s.q = fit.q;
    s.sigma_focal_px = sigma_of(Param::kFocal);
    s.sigma_cx_px = sigma_of(Param::kCx);
    s.sigma_cy_px = sigma_of(Param::kCy);
    s.sigma_k1 = sigma_of(Param::kK1);
    s.sigma_k2 = sigma_of(Param::kK2);
    s.sigma_k3 = sigma_of(Param::kK3);
    s.sigma_p1 = sigma_of(Param::kP1);
    s.sigma_p2 = sigma_of(Param::kP2);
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

CameraHoldoutSummary holdout_camera_refinement(const std::vector<CameraObservation>& obs,
                                               const CameraModel& start,
                                               const Eigen::Quaterniond& q,
                                               const CameraRefinementOptions& o, int repeats,
                                               int folds, std::uint64_t seed) {
  CameraHoldoutSummary h;
  h.rms_px = h.rms_sd_px = std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = obs.size();
  if (folds < 2 || static_cast<std::size_t>(folds) > n || repeats < 1) return h;
  h.repeats = repeats;
  h.folds = folds;
  std::vector<std::size_t> idx(n);
  double sum2_all = 0;
  std::vector<double> rms_of_repeat;
  for (int r = 0; r < repeats; ++r) {
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    std::mt19937_64 rng(seed + static_cast<std::uint64_t>(r));
    std::shuffle(idx.begin(), idx.end(), rng);
    double sum2 = 0;
    int count = 0;
    for (int fold = 0; fold < folds; ++fold) {
      // Group `fold`: the shuffled positions k with k mod folds == fold.
      std::vector<CameraObservation> fit_obs, test_obs;
      for (std::size_t k = 0; k < n; ++k)
        (static_cast<int>(k % static_cast<std::size_t>(folds)) == fold ? test_obs : fit_obs)
            .push_back(obs[idx[k]]);
      const CameraRefinementSummary s = refine_camera(fit_obs, start, q, o);
      if (!s.valid) continue;
      ++h.fits;
      const std::string set = to_string(s.freed);
      auto it = std::find_if(h.freed.begin(), h.freed.end(),
                             [&](const auto& e) { return e.first == set; });
      if (it == h.freed.end())
        h.freed.emplace_back(set, 1);
      else
        ++it->second;
      for (const auto& t : test_obs) {
        const auto p = s.camera.project_to_pixel(s.q * t.inertial);
        if (!p) continue;
        sum2 += (t.pixel - *p).squaredNorm();
        ++count;
      }
    }
    if (count == 0) continue;
    h.predictions += count;
    sum2_all += sum2;
    rms_of_repeat.push_back(std::sqrt(sum2 / count));
  }
  std::stable_sort(h.freed.begin(), h.freed.end(),
                   [](const auto& a, const auto& b) { return a.second > b.second; });
  if (h.predictions == 0) return h;
  h.rms_px = std::sqrt(sum2_all / h.predictions);
  double mean = 0, var = 0;
  for (double v : rms_of_repeat) mean += v / static_cast<double>(rms_of_repeat.size());
  for (double v : rms_of_repeat) var += (v - mean) * (v - mean);
  h.rms_sd_px = rms_of_repeat.size() > 1
                    ? std::sqrt(var / static_cast<double>(rms_of_repeat.size() - 1))
                    : 0.0;
  return h;
}

}  // namespace startrail
