#include "startrail/extract/streak_fit.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "startrail/core/star_point.h"
#include "startrail/extract/levenberg_marquardt.h"
#include "startrail/extract/pixel_gaussian.h"

namespace startrail {

namespace {

// Angle into (-π/2, π/2].
double wrap_half_turn(double a) {
  a = std::remainder(a, M_PI);
  if (a <= -M_PI / 2) a += M_PI;
  return a;
}

}  // namespace

double streak_model(double x, double y, double cx, double cy, double length, double angle,
                    double sigma, double flux, double background) {
  const double c = std::cos(angle), s = std::sin(angle);
  const double dx = x - cx, dy = y - cy;
  const double u = dx * c + dy * s, v = -dx * s + dy * c;
  const double gv = detail::kInvSqrt2Pi / sigma * std::exp(-0.5 * v * v / (sigma * sigma));
  const double L = std::abs(length);
  double along;
  if (L < 1e-3 * sigma) {
    along = detail::kInvSqrt2Pi / sigma * std::exp(-0.5 * u * u / (sigma * sigma));
  } else {
    const double k = detail::kInvSqrt2 / sigma;
    along = (std::erf((u + 0.5 * L) * k) - std::erf((u - 0.5 * L) * k)) / (2 * L);
  }
  return background + flux * gv * along;
}

CentroidEstimate fit_streak(const Image& image, const Component& comp, const CentroidOptions& o) {
  CentroidEstimate fallback = centre_of_gravity(image, comp, o);
  fallback.flags |= kFlagFitFailed;
  if (!fallback.converged || comp.pixels < 3) return fallback;
  // Initial guess from the second moments of the component pixels.
  double s = 0, sxx = 0, syy = 0, sxy = 0;
  for (const PixelRun& r : comp.runs)
    for (int x = r.x0; x < r.x1; ++x) {
      const double v = image.at(x, r.y) - comp.background;
      const double dx = x - fallback.x, dy = r.y - fallback.y;
      s += v;
      sxx += v * dx * dx;
      syy += v * dy * dy;
      sxy += v * dx * dy;
    }
  sxx /= s;
  syy /= s;
  sxy /= s;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(
      (Eigen::Matrix2d() << sxx, sxy, sxy, syy).finished());
  const double l_minor = std::max(es.eigenvalues()[0], 0.0);
  const double l_major = std::max(es.eigenvalues()[1], l_minor);
  const Eigen::Vector2d axis = es.eigenvectors().col(1);
  const double theta0 = wrap_half_turn(std::atan2(axis.y(), axis.x()));
  // Moments of the thresholded pixels underestimate the width; the window estimate is
  // usually better for σ.
  double sigma0 = std::sqrt(std::max(l_minor - 1.0 / 12.0, 0.16));
  if (o.psf_sigma > 0) sigma0 = o.psf_sigma;
  const double len0 = std::sqrt(std::max(12.0 * (l_major - l_minor), 0.0));

  const PixelWindow w = centroid_window(image, comp, o);
  struct Px {
    double x, y, value;
  };
  std::vector<Px> px;
  px.reserve(static_cast<std::size_t>(w.width()) * w.height());
  const double sat = image.info.saturation;
  double wsum = 0;
  for (int y = w.y0; y < w.y1; ++y)
    for (int x = w.x0; x < w.x1; ++x) {
      const float v = image.at(x, y);
      if (std::isfinite(v) && v < sat) {
        px.push_back({static_cast<double>(x), static_cast<double>(y), v});
        wsum += v - comp.background;
      }
    }
  if (px.size() < 10) return fallback;
  const double inv_sd = 1.0 / std::max(comp.noise, 1e-6);
  const Eigen::Index n = static_cast<Eigen::Index>(px.size());
  // Parameters: cx, cy, L, θ, σ, F, b.
  auto model_all = [&](const Eigen::VectorXd& p, Eigen::VectorXd& m) {
    m.resize(n);
    for (Eigen::Index k = 0; k < n; ++k)
      m[k] = streak_model(px[k].x, px[k].y, p[0], p[1], p[2], p[3], p[4], p[5], p[6]);
  };
  Eigen::VectorXd m0, mp, mm;
  auto problem = [&](const Eigen::VectorXd& p, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    if (!(p[4] > 0.2) || p[4] > 30 || !p.allFinite()) return false;
    if (p[0] < w.x0 - 1 || p[0] > w.x1 || p[1] < w.y0 - 1 || p[1] > w.y1) return false;
    if (std::abs(p[2]) > 2.0 * std::hypot(w.width(), w.height())) return false;
    model_all(p, m0);
    r.resize(n);
    for (Eigen::Index k = 0; k < n; ++k) r[k] = (px[k].value - m0[k]) * inv_sd;
    if (J) {
      J->resize(n, 7);
      const double steps[5] = {1e-4, 1e-4, 1e-3, 1e-4, 1e-4};
      for (int j = 0; j < 5; ++j) {
        Eigen::VectorXd q = p;
        q[j] = p[j] + steps[j];
        model_all(q, mp);
        q[j] = p[j] - steps[j];
        model_all(q, mm);
        J->col(j) = (mp - mm) * (inv_sd / (2 * steps[j]));
      }
      const double b = p[6], F = p[5];
      for (Eigen::Index k = 0; k < n; ++k) (*J)(k, 5) = F != 0 ? (m0[k] - b) / F * inv_sd : 0;
      J->col(6).setConstant(inv_sd);
    }
    return true;
  };
  Eigen::VectorXd p0(7);
  p0 << fallback.x, fallback.y, std::max(len0, 0.5), theta0, sigma0,
      wsum > 0 ? wsum : fallback.flux, comp.background;
  auto small = [&](const Eigen::VectorXd& d) {
    return std::hypot(d[0], d[1]) < o.tolerance && std::abs(d[2]) < 10 * o.tolerance;
  };
  LmResult fit = levenberg_marquardt(problem, p0, o.max_iterations, small);
  const Eigen::VectorXd& p = fit.params;
  if (!fit.converged || !(p[5] > 0) ||
      std::hypot(p[0] - fallback.x, p[1] - fallback.y) > std::abs(p[2]) / 2 + 3 * p[4] + 2)
    return fallback;
  CentroidEstimate e;
  e.x = p[0];
  e.y = p[1];
  e.streak_length = std::abs(p[2]);
  e.streak_angle = wrap_half_turn(p[3]);
  e.psf_sigma = p[4];
  e.flux = p[5];
  e.iterations = fit.iterations;
  e.flags |= kFlagStreak;
  const double dof = std::max(1.0, static_cast<double>(px.size()) - 7.0);
  const double scale = std::max(1.0, fit.chi2 / dof);
  // Position block of the covariance; the (L, θ) block may be singular for round stars, so
  // invert with a pseudo-inverse.
  Eigen::MatrixXd cov = fit.jtj.completeOrthogonalDecomposition().pseudoInverse() * scale;
  if (cov.allFinite() && cov(0, 0) > 0 && cov(1, 1) > 0)
    e.sigma_xy = std::sqrt(0.5 * (cov(0, 0) + cov(1, 1)));
  return e;
}

}  // namespace startrail
