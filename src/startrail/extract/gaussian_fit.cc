#include "startrail/extract/gaussian_fit.h"

#include <algorithm>
#include <cmath>

#include "startrail/core/star_point.h"
#include "startrail/extract/levenberg_marquardt.h"
#include "startrail/extract/pixel_gaussian.h"

namespace startrail {

namespace {

struct WindowPixel {
  int x, y;
  double value;
};

}  // namespace

double pixel_gaussian_fraction(double d, double sigma) {
  return detail::pixel_gaussian_factor(d, sigma).e;
}

CentroidEstimate fit_gaussian(const Image& image, const Component& c, const CentroidOptions& o) {
  CentroidEstimate start = weighted_centre_of_gravity(image, c, o);
  const PixelWindow w = centroid_window(image, c, o);
  std::vector<WindowPixel> px;
  px.reserve(static_cast<std::size_t>(w.width()) * w.height());
  const double sat = image.info.saturation;
  for (int y = w.y0; y < w.y1; ++y)
    for (int x = w.x0; x < w.x1; ++x) {
      const float v = image.at(x, y);
      if (std::isfinite(v) && v < sat) px.push_back({x, y, v});
    }
  CentroidEstimate fallback = centre_of_gravity(image, c, o);
  fallback.flags |= kFlagFitFailed;
  if (px.size() < 8 || !start.converged) return fallback;

  const double noise2 = std::max(c.noise * c.noise, 1e-12);
  std::vector<double> inv_sd(px.size(), 1.0 / std::sqrt(noise2));
  std::vector<detail::PixelGaussianFactor> fx(static_cast<std::size_t>(w.width())),
      fy(static_cast<std::size_t>(w.height()));
  auto problem = [&](const Eigen::VectorXd& p, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    const double cx = p[0], cy = p[1], s = p[2], F = p[3], b = p[4];
    if (!(s > 0.2) || s > 50 || !std::isfinite(cx) || !std::isfinite(cy)) return false;
    if (cx < w.x0 - 1 || cx > w.x1 || cy < w.y0 - 1 || cy > w.y1) return false;
    for (int i = 0; i < w.width(); ++i) fx[i] = detail::pixel_gaussian_factor(w.x0 + i - cx, s);
    for (int j = 0; j < w.height(); ++j) fy[j] = detail::pixel_gaussian_factor(w.y0 + j - cy, s);
    r.resize(static_cast<Eigen::Index>(px.size()));
    if (J) J->resize(static_cast<Eigen::Index>(px.size()), 5);
    for (std::size_t k = 0; k < px.size(); ++k) {
      const detail::PixelGaussianFactor& a = fx[px[k].x - w.x0];
      const detail::PixelGaussianFactor& bb = fy[px[k].y - w.y0];
      const double m = b + F * a.e * bb.e;
      const double is = inv_sd[k];
      const Eigen::Index kk = static_cast<Eigen::Index>(k);
      r[kk] = (px[k].value - m) * is;
      if (J) {
        (*J)(kk, 0) = F * a.d_c * bb.e * is;
        (*J)(kk, 1) = F * a.e * bb.d_c * is;
        (*J)(kk, 2) = F * (a.d_s * bb.e + a.e * bb.d_s) * is;
        (*J)(kk, 3) = a.e * bb.e * is;
        (*J)(kk, 4) = is;
      }
    }
    return true;
  };
  Eigen::VectorXd p0(5);
  p0 << start.x, start.y, std::max(0.5, start.psf_sigma), std::max(start.flux, 1e-6), c.background;
  // Flux start: the window sum above the background.
  double wsum = 0;
  for (const auto& q : px) wsum += q.value - c.background;
  if (wsum > 0) p0[3] = wsum;
  auto small = [&](const Eigen::VectorXd& d) {
    return std::hypot(d[0], d[1]) < o.tolerance && std::abs(d[2]) < o.tolerance &&
           std::abs(d[3]) < 1e-6 * std::abs(p0[3]);
  };
  LmResult fit = levenberg_marquardt(problem, p0, o.max_iterations, small);
  if (o.gain > 0 && fit.converged) {
    // Second pass with photon-noise weights from the fitted model.
    const Eigen::VectorXd& p = fit.params;
    for (std::size_t k = 0; k < px.size(); ++k) {
      const double sig = p[3] * detail::pixel_gaussian_factor(px[k].x - p[0], p[2]).e *
                         detail::pixel_gaussian_factor(px[k].y - p[1], p[2]).e;
      inv_sd[k] = 1.0 / std::sqrt(noise2 + std::max(sig, 0.0) / o.gain);
    }
    fit = levenberg_marquardt(problem, fit.params, o.max_iterations, small);
  }
  const Eigen::VectorXd& p = fit.params;
  if (!fit.converged || !(p[3] > 0) || std::hypot(p[0] - start.x, p[1] - start.y) > 3 * p[2] + 2)
    return fallback;
  CentroidEstimate e;
  e.x = p[0];
  e.y = p[1];
  e.psf_sigma = p[2];
  e.flux = p[3];
  e.iterations = fit.iterations;
  const double dof = std::max(1.0, static_cast<double>(px.size()) - 5.0);
  const double scale = std::max(1.0, fit.chi2 / dof);
  Eigen::MatrixXd cov = fit.jtj.inverse() * scale;
  if (cov.allFinite() && cov(0, 0) > 0 && cov(1, 1) > 0)
    e.sigma_xy = std::sqrt(0.5 * (cov(0, 0) + cov(1, 1)));
  return e;
}

}  // namespace startrail
