#include "startrail/extract/centroid.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/extract/component_moments.h"
#include "startrail/extract/gaussian_fit.h"
#include "startrail/extract/streak_fit.h"

namespace startrail {

namespace {

struct MethodName {
  CentroidMethod method;
  std::string_view name;
};
constexpr MethodName kMethods[] = {{CentroidMethod::kCog, "cog"},
                                   {CentroidMethod::kIwcog, "iwcog"},
                                   {CentroidMethod::kGauss, "gauss"},
                                   {CentroidMethod::kStreak, "streak"}};

double pixel_variance(double noise, double signal, double gain) {
  double v = noise * noise;
  if (gain > 0 && signal > 0) v += signal / gain;
  return v;
}

}  // namespace

double cog_sigma(const Image& image, const Component& c, const CentroidOptions& o, double x,
                 double y, double flux) {
  if (!(flux > 0)) return 0;
  const double pixel_noise = c.pixel_noise > 0 ? c.pixel_noise : c.noise;
  // 1. Pixel noise: ∂x̂/∂I_i = (x_i − x̂)/S. 2. The background level's error δb, common to
  // the aperture: δx̂ = −δb Σ(x_i − x̂)/S.
  double vx = 0, vy = 0, ax = 0, ay = 0;
  for (const PixelRun& r : c.runs) {
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * image.width;
    const double dy = r.y - y;
    for (int px = r.x0; px < r.x1; ++px) {
      const double var = pixel_variance(pixel_noise, row[px] - c.background, o.gain);
      const double dx = px - x;
      vx += dx * dx * var;
      vy += dy * dy * var;
      ax += dx;
      ay += dy;
    }
  }
  const double level2 = c.level_error * c.level_error;
  vx += level2 * ax * ax;
  vy += level2 * ay * ay;
  // 3. Truncation: the aperture (the pixels above the threshold) cuts the star's wings
  // unevenly, pulling the centre of gravity towards the aperture's own centre by
  //   b = Σ_A (x_i − x̂) P_i / Σ_A P_i,
  // P_i a model of the star at the estimate: a Gaussian PSF of σ moved uniformly over a
  // segment of length L (L = 0: a static star). Orientation and L from the aperture's second
  // moments (major − minor = L²/12), σ from the window's flux and peak (for L = 0,
  // σ² = flux / (2π·peak); the moments of the truncated aperture alone are too small).
  // Deterministic for a given sub-pixel phase, an error of RMS |b| over the phases the stars
  // of a field take: added as b².
  double mxx = 0, myy = 0, mxy = 0, mw = 0;
  for (const PixelRun& r : c.runs) {
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * image.width;
    const double dy = r.y - y;
    for (int px = r.x0; px < r.x1; ++px) {
      const double v = std::max(0.0, static_cast<double>(row[px]) - c.background);
      const double dx = px - x;
      mxx += v * dx * dx;
      myy += v * dy * dy;
      mxy += v * dx * dy;
      mw += v;
    }
  }
  double bias2 = 0;
  const double sw = estimate_psf_sigma(image, c, o);
  const double s2 = sw * sw + 1.0 / 12.0;
  if (mw > 0) {
    mxx /= mw;
    myy /= mw;
    mxy /= mw;
    const double tr = mxx + myy, det = mxx * myy - mxy * mxy;
    const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
    const double major = 0.5 * tr + disc, minor = std::max(1e-6, 0.5 * tr - disc);
    const double angle = 0.5 * std::atan2(2 * mxy, mxx - myy);
    const double ux = std::cos(angle), uy = std::sin(angle);
    // Length from the moments; then the PSF σ for which the segment model has the measured
    // peak-to-flux ratio 1 / (2π s²): erf(L / (2√2 σ)) / (√(2π) σ L) (→ 1 / (2π σ²) as
    // L → 0), decreasing in σ, solved by bisection.
    const double len = std::sqrt(std::max(0.0, 12 * (major - minor)));
    double sig2 = s2;
    if (len > 0.5) {
      const double target = 1 / (2 * M_PI * s2);
      double lo = 0.2, hi = 20;
      for (int it = 0; it < 40; ++it) {
        const double mid = 0.5 * (lo + hi);
        const double h =
            std::erf(len / (2 * std::sqrt(2.0) * mid)) / (std::sqrt(2 * M_PI) * mid * len);
        (h > target ? lo : hi) = mid;
      }
      sig2 = 0.25 * (lo + hi) * (lo + hi);
    }
    const double inv = 1.0 / std::sqrt(2 * sig2);
    double pm = 0, bx = 0, by = 0;
    if (len > 0.5) {
      for (const PixelRun& r : c.runs) {
        const double dy = r.y - y;
        for (int px = r.x0; px < r.x1; ++px) {
          const double dx = px - x;
          const double a = dx * ux + dy * uy, t = -dx * uy + dy * ux;
          const double along =
              (std::erf((a + 0.5 * len) * inv) - std::erf((a - 0.5 * len) * inv)) / len;
          const double p = along * std::exp(-t * t * inv * inv);
          pm += p;
          bx += p * dx;
          by += p * dy;
        }
      }
    } else {
      // A round star: the Gaussian is separable in x and y (the rotation to the moments'
      // axes leaves a² + t² = dx² + dy²), so one exp per column and per row of the bounding
      // box instead of two per pixel — these were ~6 % of a frame's extraction.
      int x0 = c.runs.front().x0, x1 = c.runs.front().x1;  // the runs' columns [x0, x1)
      for (const PixelRun& r : c.runs) x0 = std::min(x0, r.x0), x1 = std::max(x1, r.x1);
      thread_local std::vector<double> gx;
      gx.resize(static_cast<std::size_t>(x1 - x0));
      for (int px = x0; px < x1; ++px) {
        const double dx = px - x;
        gx[static_cast<std::size_t>(px - x0)] = std::exp(-dx * dx * inv * inv);
      }
      for (const PixelRun& r : c.runs) {
        const double dy = r.y - y;
        const double gy = std::exp(-dy * dy * inv * inv);
        for (int px = r.x0; px < r.x1; ++px) {
          const double dx = px - x;
          const double p = gx[static_cast<std::size_t>(px - x0)] * gy;
          pm += p;
          bx += p * dx;
          by += p * dy;
        }
      }
    }
    if (pm > 0) bias2 = (bx * bx + by * by) / (pm * pm);
  }
  return std::sqrt(0.5 * (vx + vy) / (flux * flux) + 0.5 * bias2);
}

std::optional<CentroidMethod> parse_centroid_method(std::string_view name) {
  for (const auto& m : kMethods)
    if (m.name == name) return m.method;
  return std::nullopt;
}

std::string_view centroid_method_name(CentroidMethod method) {
  for (const auto& m : kMethods)
    if (m.method == method) return m.name;
  return "unknown";
}

std::string centroid_method_names() {
  std::string s;
  for (const auto& m : kMethods) {
    if (!s.empty()) s += '|';
    s += m.name;
  }
  return s;
}

PixelWindow centroid_window(const Image& image, const Component& c, const CentroidOptions& o) {
  PixelWindow w;
  const int m = std::max(0, o.window_margin);
  w.x0 = std::max(0, c.x_min - m);
  w.y0 = std::max(0, c.y_min - m);
  w.x1 = std::min(image.width, c.x_max + 1 + m);
  w.y1 = std::min(image.height, c.y_max + 1 + m);
  const int cap = std::max(3, o.max_window);
  // Crop an oversized window symmetrically about the peak.
  if (w.width() > cap) {
    w.x0 = std::clamp(c.peak_x - cap / 2, 0, std::max(0, image.width - cap));
    w.x1 = std::min(image.width, w.x0 + cap);
  }
  if (w.height() > cap) {
    w.y0 = std::clamp(c.peak_y - cap / 2, 0, std::max(0, image.height - cap));
    w.y1 = std::min(image.height, w.y0 + cap);
  }
  return w;
}

CentroidEstimate centre_of_gravity(const Image& image, const Component& c,
                                   const CentroidOptions& o) {
  CentroidEstimate e;
  const auto [s, sx, sy] = component_sums(image, c);
  if (!(s > 0)) {
    e.x = c.peak_x;
    e.y = c.peak_y;
    e.converged = false;
    return e;
  }
  e.x = sx / s;
  e.y = sy / s;
  e.flux = s;
  e.sigma_xy = cog_sigma(image, c, o, e.x, e.y, s);
  return e;
}

double estimate_psf_sigma(const Image& image, const Component& c, const CentroidOptions& o) {
  if (o.psf_sigma > 0) return o.psf_sigma;
  const PixelWindow w = centroid_window(image, c, o);
  double flux = 0;
  for (int y = w.y0; y < w.y1; ++y)
    for (int x = w.x0; x < w.x1; ++x) {
      const float v = image.at(x, y);
      if (std::isfinite(v)) flux += v - c.background;
    }
  const double peak = c.peak_value - c.background;
  if (!(peak > 0) || !(flux > 0)) return 1.0;
  const double s2 = flux / (2 * M_PI * peak) - 1.0 / 12.0;
  return std::clamp(std::sqrt(std::max(s2, 0.0)), 0.4, 10.0);
}

CentroidEstimate weighted_centre_of_gravity(const Image& image, const Component& c,
                                            const CentroidOptions& o) {
  CentroidEstimate e = centre_of_gravity(image, c, o);
  if (!e.converged) return e;
  const PixelWindow w = centroid_window(image, c, o);
  const double sw = estimate_psf_sigma(image, c, o);
  e.psf_sigma = sw;
  const double inv2s2 = 1.0 / (2 * sw * sw);
  std::vector<double> wx(static_cast<std::size_t>(w.width())),
      wy(static_cast<std::size_t>(w.height()));
  e.converged = false;
  double x = e.x, y = e.y;
  double sum_w = 0;
  for (int it = 0; it < o.max_iterations; ++it) {
    e.iterations = it + 1;
    for (int i = 0; i < w.width(); ++i) {
      const double d = w.x0 + i - x;
      wx[i] = std::exp(-d * d * inv2s2);
    }
    for (int j = 0; j < w.height(); ++j) {
      const double d = w.y0 + j - y;
      wy[j] = std::exp(-d * d * inv2s2);
    }
    double s = 0, sx = 0, sy = 0;
    for (int j = 0; j < w.height(); ++j) {
      const float* row = image.data.data() + static_cast<std::size_t>(w.y0 + j) * image.width;
      for (int i = 0; i < w.width(); ++i) {
        const float raw = row[w.x0 + i];
        if (!std::isfinite(raw)) continue;
        const double v = (raw - c.background) * wx[i] * wy[j];
        s += v;
        sx += v * (w.x0 + i);
        sy += v * (w.y0 + j);
      }
    }
    if (!(s > 0)) return centre_of_gravity(image, c, o);
    const double nx = sx / s, ny = sy / s;
    const double step = std::hypot(nx - x, ny - y);
    x = nx;
    y = ny;
    sum_w = s;
    if (step < o.tolerance) {
      e.converged = true;
      break;
    }
    if (std::abs(x - e.x) > w.width() || std::abs(y - e.y) > w.height()) break;  // runaway
  }
  if (!e.converged) {
    CentroidEstimate f = centre_of_gravity(image, c, o);
    f.flags |= kFlagFitFailed;
    return f;
  }
  // Error propagation through the fixed point G(x̂) = Σ w_i(x̂) I_i (x_i − x̂) = 0:
  // δx̂ = −Σ w_i (x_i − x̂) δI_i / (∂G/∂x̂), ∂G/∂x̂ = Σ w_i I_i ((x_i − x̂)²/σ_w² − 1).
  double gx = 0, gy = 0, vx = 0, vy = 0;
  for (int j = 0; j < w.height(); ++j) {
    const double dy = w.y0 + j - y;
    const double wyj = std::exp(-dy * dy * inv2s2);
    for (int i = 0; i < w.width(); ++i) {
      const float raw = image.at(w.x0 + i, w.y0 + j);
      if (!std::isfinite(raw)) continue;
      const double dx = w.x0 + i - x;
      const double wt = std::exp(-dx * dx * inv2s2) * wyj;
      const double v = raw - c.background;
      gx += wt * v * (dx * dx / (sw * sw) - 1);
      gy += wt * v * (dy * dy / (sw * sw) - 1);
      const double var = pixel_variance(c.pixel_noise > 0 ? c.pixel_noise : c.noise, v, o.gain);
      vx += wt * wt * dx * dx * var;
      vy += wt * wt * dy * dy * var;
    }
  }
  (void)sum_w;
  e.x = x;
  e.y = y;
  if (gx != 0 && gy != 0) e.sigma_xy = std::sqrt(0.5 * (vx / (gx * gx) + vy / (gy * gy)));
  return e;
}

namespace {

template <CentroidEstimate (*F)(const Image&, const Component&, const CentroidOptions&),
          CentroidMethod M>
class FunctionCentroider final : public Centroider {
 public:
  explicit FunctionCentroider(const CentroidOptions& o) : options_(o) {}
  CentroidMethod method() const override { return M; }
  CentroidEstimate estimate(const Image& image, const Component& c) const override {
    return F(image, c, options_);
  }

 private:
  CentroidOptions options_;
};

}  // namespace

std::unique_ptr<Centroider> make_centroider(CentroidMethod method, const CentroidOptions& o) {
  switch (method) {
    case CentroidMethod::kCog:
      return std::make_unique<FunctionCentroider<&centre_of_gravity, CentroidMethod::kCog>>(o);
    case CentroidMethod::kIwcog:
      return std::make_unique<
          FunctionCentroider<&weighted_centre_of_gravity, CentroidMethod::kIwcog>>(o);
    case CentroidMethod::kGauss:
      return std::make_unique<FunctionCentroider<&fit_gaussian, CentroidMethod::kGauss>>(o);
    case CentroidMethod::kStreak:
      return std::make_unique<FunctionCentroider<&fit_streak, CentroidMethod::kStreak>>(o);
  }
  return nullptr;
}

}  // namespace startrail
