#include "startrail/extract/blend_split.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/extract/component_moments.h"
#include "startrail/extract/levenberg_marquardt.h"
#include "startrail/extract/pixel_gaussian.h"
#include "startrail/extract/streak_fit.h"

namespace startrail {

namespace {

struct FitPixel {
  int x, y;
  double value;   // ADU
  double inv_sd;  // 1 / σ of the pixel, ADU⁻¹
};

// n circular pixel-integrated Gaussians with one σ over the window pixels. Parameters:
// x₁, y₁, …, xₙ, yₙ, σ, F₁ … Fₙ, b.
class MultiPsfProblem {
 public:
  MultiPsfProblem(const std::vector<FitPixel>& px, const PixelWindow& w, int stars)
      : px_(px),
        w_(w),
        n_(stars),
        fx_(static_cast<std::size_t>(stars)),
        fy_(static_cast<std::size_t>(stars)) {
    for (auto& v : fx_) v.resize(static_cast<std::size_t>(w.width()));
    for (auto& v : fy_) v.resize(static_cast<std::size_t>(w.height()));
  }
  Eigen::Index size() const { return 3 * n_ + 2; }

  bool operator()(const Eigen::VectorXd& p, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    const double s = p[2 * n_];
    if (!(s > 0.3) || s > 10) return false;
    for (int j = 0; j < n_; ++j) {
      const double cx = p[2 * j], cy = p[2 * j + 1];
      if (!std::isfinite(cx) || !std::isfinite(cy)) return false;
      if (cx < w_.x0 - 1 || cx > w_.x1 || cy < w_.y0 - 1 || cy > w_.y1) return false;
      for (int i = 0; i < w_.width(); ++i)
        fx_[j][i] = detail::pixel_gaussian_factor(w_.x0 + i - cx, s);
      for (int i = 0; i < w_.height(); ++i)
        fy_[j][i] = detail::pixel_gaussian_factor(w_.y0 + i - cy, s);
    }
    const Eigen::Index m = static_cast<Eigen::Index>(px_.size());
    r.resize(m);
    if (J) J->setZero(m, size());
    const double b = p[3 * n_ + 1];
    for (Eigen::Index k = 0; k < m; ++k) {
      const FitPixel& q = px_[static_cast<std::size_t>(k)];
      double model = b;
      for (int j = 0; j < n_; ++j) {
        const detail::PixelGaussianFactor& a = fx_[j][q.x - w_.x0];
        const detail::PixelGaussianFactor& c = fy_[j][q.y - w_.y0];
        const double F = p[2 * n_ + 1 + j];
        model += F * a.e * c.e;
        if (J) {
          (*J)(k, 2 * j) = F * a.d_c * c.e * q.inv_sd;
          (*J)(k, 2 * j + 1) = F * a.e * c.d_c * q.inv_sd;
          (*J)(k, 2 * n_) += F * (a.d_s * c.e + a.e * c.d_s) * q.inv_sd;
          (*J)(k, 2 * n_ + 1 + j) = a.e * c.e * q.inv_sd;
        }
      }
      if (J) (*J)(k, 3 * n_ + 1) = q.inv_sd;
      r[k] = (q.value - model) * q.inv_sd;
    }
    return true;
  }

  // Model minus background (the stars' light) at pixel k, after a call with p.
  double stars_at(const Eigen::VectorXd& p, std::size_t k) const {
    double v = 0;
    const FitPixel& q = px_[k];
    for (int j = 0; j < n_; ++j)
      v += p[2 * n_ + 1 + j] * fx_[j][q.x - w_.x0].e * fy_[j][q.y - w_.y0].e;
    return v;
  }

 private:
  const std::vector<FitPixel>& px_;
  PixelWindow w_;
  int n_;
  std::vector<std::vector<detail::PixelGaussianFactor>> fx_, fy_;
};

LmResult fit(MultiPsfProblem& problem, const Eigen::VectorXd& p0, const CentroidOptions& co) {
  const int n = static_cast<int>((p0.size() - 2) / 3);
  auto small = [&](const Eigen::VectorXd& d) {
    double shift = 0;
    for (int j = 0; j < n; ++j) shift = std::max(shift, std::hypot(d[2 * j], d[2 * j + 1]));
    return shift < co.tolerance && std::abs(d[2 * n]) < co.tolerance;
  };
  LmResult r = levenberg_marquardt(problem, p0, std::max(1, co.max_iterations), small);
  if (r.iterations == 0) r.chi2 = std::numeric_limits<double>::infinity();  // invalid start
  return r;
}

bool on_component(const Component& c, double x, double y) {
  const int ix = static_cast<int>(std::lround(x)), iy = static_cast<int>(std::lround(y));
  for (const PixelRun& r : c.runs)
    if (r.y == iy && ix >= r.x0 && ix < r.x1) return true;
  return false;
}

// χ² of the streak model fitted by fit_streak, with its flux and background re-fitted
// linearly on these pixels and weights (+inf when the streak fit failed).
double streak_chi2(const Image& image, const Component& c, const CentroidOptions& co,
                   const std::vector<FitPixel>& px) {
  const CentroidEstimate e = fit_streak(image, c, co);
  if ((e.flags & kFlagFitFailed) || !(e.psf_sigma > 0))
    return std::numeric_limits<double>::infinity();
  Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  std::vector<double> shape(px.size());
  for (std::size_t k = 0; k < px.size(); ++k) {
    shape[k] = streak_model(px[k].x, px[k].y, e.x, e.y, e.streak_length, e.streak_angle,
                            e.psf_sigma, 1.0, 0.0);
    const double w = px[k].inv_sd * px[k].inv_sd;
    A(0, 0) += w * shape[k] * shape[k];
    A(0, 1) += w * shape[k];
    A(1, 1) += w;
    g[0] += w * shape[k] * px[k].value;
    g[1] += w * px[k].value;
  }
  A(1, 0) = A(0, 1);
  const Eigen::Vector2d fb = A.ldlt().solve(g);
  if (!fb.allFinite()) return std::numeric_limits<double>::infinity();
  double chi2 = 0;
  for (std::size_t k = 0; k < px.size(); ++k) {
    const double r = (px[k].value - fb[0] * shape[k] - fb[1]) * px[k].inv_sd;
    chi2 += r * r;
  }
  return chi2;
}

}  // namespace

Elongation component_elongation(const Image& image, const Component& c) {
  Elongation out;
  const auto [s, sx, sy] = component_sums(image, c);
  if (!(s > 0)) return out;
  const double mx = sx / s, my = sy / s;
  double e1 = 0, e2 = 0, trace = 0;
  for (const PixelRun& r : c.runs) {
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * image.width;
    for (int x = r.x0; x < r.x1; ++x) {
      const double v = row[x] - c.background, dx = x - mx, dy = r.y - my;
      e1 += v * (dx * dx - dy * dy);
      e2 += v * 2 * dx * dy;
      trace += v * (dx * dx + dy * dy);
    }
  }
  e1 /= s;
  e2 /= s;
  if (trace > 0) out.ellipticity = std::hypot(e1, e2) / (trace / s);
  // Linear propagation of the background noise (centroid held fixed).
  double v1 = 0, v2 = 0;
  for (const PixelRun& r : c.runs)
    for (int x = r.x0; x < r.x1; ++x) {
      const double dx = x - mx, dy = r.y - my;
      const double a = dx * dx - dy * dy - e1, b = 2 * dx * dy - e2;
      v1 += a * a;
      v2 += b * b;
    }
  const double n2 = c.noise * c.noise / (s * s);
  v1 *= n2;
  v2 *= n2;
  double z2 = 0;
  if (v1 > 0) z2 += e1 * e1 / v1;
  if (v2 > 0) z2 += e2 * e2 / v2;
  out.z = std::sqrt(z2);
  return out;
}

BlendSplitResult split_blend(const Image& image, const Component& c,
                             const CentroidOptions& centroid_options, const BlendSplitOptions& o) {
  // The fits here decide one or two stars; positions to 1e-3 px and at most 15 iterations
  // are enough (the noise-limited accuracy is ~0.01 px) and bound the cost of fits that
  // wander (a second star fitted to noise is poorly constrained).
  CentroidOptions co = centroid_options;
  co.max_iterations = std::min(co.max_iterations, 15);
  co.tolerance = std::max(co.tolerance, 1e-3);
  BlendSplitResult out;
  if (c.pixels < std::max(3, o.min_pixels)) return out;
  if (!c.blended) {
    const Elongation e = component_elongation(image, c);
    out.elongation_z = e.z;
    if (e.z < o.screen_sigma || e.ellipticity < o.min_ellipticity) return out;
  }
  out.candidate = true;

  const PixelWindow w = centroid_window(image, c, co);
  const double sat = image.info.saturation;
  const double noise2 = std::max(c.noise * c.noise, 1e-12);
  std::vector<FitPixel> px;
  px.reserve(static_cast<std::size_t>(w.width()) * static_cast<std::size_t>(w.height()));
  for (int y = w.y0; y < w.y1; ++y)
    for (int x = w.x0; x < w.x1; ++x) {
      const float v = image.at(x, y);
      if (std::isfinite(v) && v < sat) px.push_back({x, y, v, 1.0 / std::sqrt(noise2)});
    }
  const double npx = static_cast<double>(px.size());
  if (npx < 16) return out;

  // Single star, started from the weighted centre of gravity.
  const CentroidEstimate start = weighted_centre_of_gravity(image, c, co);
  double wsum = 0;
  for (const FitPixel& q : px) wsum += q.value - c.background;
  Eigen::VectorXd p1(5);
  p1 << start.x, start.y, std::clamp(start.psf_sigma, 0.5, 5.0),
      std::max(wsum, std::max(start.flux, 1e-6)), c.background;
  MultiPsfProblem single(px, w, 1), pair(px, w, 2);
  LmResult f1 = fit(single, p1, co);
  if (!std::isfinite(f1.chi2)) return out;

  // Pair, from two starts: (a) the single star plus a second one at the largest residual
  // among the component's pixels; (b) two equal stars on the principal axis of the moments.
  Eigen::VectorXd r1;
  if (!single(f1.params, r1, nullptr)) return out;  // no valid start (e.g. a cropped window)
  double best = -std::numeric_limits<double>::infinity();
  int bx = c.peak_x, by = c.peak_y;
  for (std::size_t k = 0; k < px.size(); ++k)
    if (r1[static_cast<Eigen::Index>(k)] > best && on_component(c, px[k].x, px[k].y)) {
      best = r1[static_cast<Eigen::Index>(k)];
      bx = px[k].x;
      by = px[k].y;
    }
  const double Fs = std::max(f1.params[3], 1e-6), sig0 = f1.params[2];
  double f2 = 0;
  for (std::size_t k = 0; k < px.size(); ++k)
    if (std::abs(px[k].x - bx) <= 1 && std::abs(px[k].y - by) <= 1)
      f2 += r1[static_cast<Eigen::Index>(k)] / px[k].inv_sd;
  f2 = std::clamp(f2 / 0.6, 0.05 * Fs, 0.5 * Fs);
  const double q = f2 / Fs;
  Eigen::VectorXd pa(8);
  pa << f1.params[0] - q * (bx - f1.params[0]), f1.params[1] - q * (by - f1.params[1]), bx, by,
      std::max(0.5, 0.9 * sig0), Fs - f2, f2, f1.params[4];
  LmResult f2a = fit(pair, pa, co);
  // Significance with the background weights (photon noise only lowers it) and the other
  // acceptance tests of a pair fit.
  auto passes = [&](const LmResult& single_fit, const LmResult& pair_fit) {
    if (!std::isfinite(pair_fit.chi2)) return false;
    const Eigen::VectorXd& q2 = pair_fit.params;
    const double sc = std::max(1.0, pair_fit.chi2 / std::max(1.0, npx - 8));
    return (single_fit.chi2 - pair_fit.chi2) / sc >= o.split_sigma * o.split_sigma && q2[5] > 0 &&
           q2[6] > 0 && std::hypot(q2[0] - q2[2], q2[1] - q2[3]) >= o.min_separation &&
           on_component(c, q2[0], q2[1]) && on_component(c, q2[2], q2[3]);
  };
  if (!passes(f1, f2a)) {
    // Two equal stars on the principal axis of the component's central second moments,
    // d apart (λ₁ − λ₂ = d²/4 for two equal stars).
    double s = 0, sx = 0, sy = 0;
    for (const PixelRun& r : c.runs)
      for (int x = r.x0; x < r.x1; ++x) {
        const double v = image.at(x, r.y) - c.background;
        s += v;
        sx += v * x;
        sy += v * r.y;
      }
    if (s > 0) {
      const double mx = sx / s, my = sy / s;
      double sxx = 0, syy = 0, sxy = 0;
      for (const PixelRun& r : c.runs)
        for (int x = r.x0; x < r.x1; ++x) {
          const double v = image.at(x, r.y) - c.background, dx = x - mx, dy = r.y - my;
          sxx += v * dx * dx;
          syy += v * dy * dy;
          sxy += v * dx * dy;
        }
      sxx /= s;
      syy /= s;
      sxy /= s;
      const double half_diff = std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
      const double half = std::clamp(std::sqrt(2 * half_diff), 0.75, 8.0);  // d/2
      const double ang = 0.5 * std::atan2(2 * sxy, sxx - syy);
      Eigen::VectorXd pb(8);
      pb << mx + half * std::cos(ang), my + half * std::sin(ang), mx - half * std::cos(ang),
          my - half * std::sin(ang), std::max(0.5, std::min(0.9 * sig0, 2.0)), 0.5 * Fs, 0.5 * Fs,
          f1.params[4];
      LmResult f2b = fit(pair, pb, co);
      if (f2b.chi2 < f2a.chi2) f2a = f2b;
    }
  }
  if (!passes(f1, f2a)) return out;

  // Photon noise: the gain given, or an effective one from the pair's residuals,
  // E[res² − σ_b²] = light / gain, estimated as a ratio of sums (no weight on the brightest
  // pixels) over the pixels whose model is below 80 % of the saturation level (the clip at
  // saturation truncates the noise of those above).
  Eigen::VectorXd r2;
  if (!pair(f2a.params, r2, nullptr)) return out;
  std::vector<double> light(px.size());
  double excess = 0, light_sum = 0, light_max = 0;
  for (std::size_t k = 0; k < px.size(); ++k) {
    light[k] = std::max(0.0, pair.stars_at(f2a.params, k));
    light_max = std::max(light_max, light[k]);
    if (f2a.params[7] + light[k] >= 0.8 * sat) continue;
    const double res = r2[static_cast<Eigen::Index>(k)] / px[k].inv_sd;
    excess += res * res - noise2;
    light_sum += light[k];
  }
  const double per_adu =
      co.gain > 0 ? 1.0 / co.gain : (light_sum > 0 ? std::max(0.0, excess / light_sum) : 0.0);
  if (per_adu * light_max > 0.1 * noise2) {
    for (std::size_t k = 0; k < px.size(); ++k)
      px[k].inv_sd = 1.0 / std::sqrt(noise2 + per_adu * light[k]);
    f1 = fit(single, f1.params, co);
    f2a = fit(pair, f2a.params, co);
    if (!std::isfinite(f1.chi2) || !std::isfinite(f2a.chi2)) return out;
  }
  const Eigen::VectorXd& p = f2a.params;
  out.chi2_single = f1.chi2;
  out.chi2_pair = f2a.chi2;
  const double scale = std::max(1.0, f2a.chi2 / std::max(1.0, npx - 8));
  const double drop = (f1.chi2 - f2a.chi2) / scale;
  out.significance = drop > 0 ? std::sqrt(drop) : 0;
  out.separation = std::hypot(p[0] - p[2], p[1] - p[3]);
  out.chi2_streak = std::numeric_limits<double>::infinity();
  if (out.significance < o.split_sigma || !(p[5] > 0) || !(p[6] > 0) ||
      out.separation < o.min_separation || !on_component(c, p[0], p[1]) ||
      !on_component(c, p[2], p[3]))
    return out;
  int order[2] = {0, 1};
  if (p[6] > p[5]) std::swap(order[0], order[1]);
  // Near a saturated core the flat top and the clipped noise are not modelled: the fainter
  // star must be at least 2·min_separation from every saturated pixel.
  const int faint = order[1];
  if (c.saturated)
    for (int y = w.y0; y < w.y1; ++y)
      for (int x = w.x0; x < w.x1; ++x)
        if (image.at(x, y) >= sat &&
            std::hypot(x - p[2 * faint], y - p[2 * faint + 1]) < 2 * o.min_separation)
          return out;
  out.chi2_streak = streak_chi2(image, c, co, px);
  if ((out.chi2_streak - f2a.chi2) / scale < std::log(npx)) return out;

  const Eigen::MatrixXd cov = f2a.jtj.inverse() * scale;
  for (int i = 0; i < 2; ++i) {
    const int j = order[i];
    SplitStar& s = out.stars[i];
    s.x = p[2 * j];
    s.y = p[2 * j + 1];
    s.flux = p[5 + j];
    const double v = 0.5 * (cov(2 * j, 2 * j) + cov(2 * j + 1, 2 * j + 1));
    s.sigma_xy = std::isfinite(v) && v > 0 ? std::sqrt(v) : 0;
    s.peak = image.at(static_cast<int>(std::lround(s.x)), static_cast<int>(std::lround(s.y))) -
             c.background;
  }
  out.split = true;
  return out;
}

}  // namespace startrail
