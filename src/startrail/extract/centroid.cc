#include "startrail/extract/centroid.h"

#include <algorithm>
#include <cmath>

#include "startrail/core/star_point.h"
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
  double s = 0, sx = 0, sy = 0;
  for (const PixelRun& r : c.runs) {
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * image.width;
    for (int x = r.x0; x < r.x1; ++x) {
      const double v = row[x] - c.background;
      s += v;
      sx += v * x;
      sy += v * r.y;
    }
  }
  if (!(s > 0)) {
    e.x = c.peak_x;
    e.y = c.peak_y;
    e.converged = false;
    return e;
  }
  e.x = sx / s;
  e.y = sy / s;
  e.flux = s;
  // Linear error propagation: ∂x̂/∂I_i = (x_i − x̂)/S.
  double vx = 0, vy = 0;
  for (const PixelRun& r : c.runs) {
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * image.width;
    const double dy2 = (r.y - e.y) * (r.y - e.y);
    for (int x = r.x0; x < r.x1; ++x) {
      const double var = pixel_variance(c.noise, row[x] - c.background, o.gain);
      vx += (x - e.x) * (x - e.x) * var;
      vy += dy2 * var;
    }
  }
  e.sigma_xy = std::sqrt(0.5 * (vx + vy)) / s;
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
      const double var = pixel_variance(c.noise, v, o.gain);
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
