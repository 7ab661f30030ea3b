#include "startrail/extract/streak_fragments.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

namespace startrail {

namespace {

// Tables of Φ(z) (standard normal CDF) and exp(−z²/2) for |z| ≤ 8 every 1/128, with linear
// interpolation (error < 3e-6, far below the pixel noise's effect on a weight).
constexpr int kTableSteps = 128;
const double kInvSqrt2Pi = 1 / std::sqrt(2 * M_PI);
constexpr double kTableRange = 8.0;
constexpr int kTableSize = static_cast<int>(kTableRange * kTableSteps) * 2 + 2;

struct NormalTables {
  std::array<double, kTableSize> cdf{}, gauss{};
  NormalTables() {
    for (int i = 0; i < kTableSize; ++i) {
      const double z = -kTableRange + static_cast<double>(i) / kTableSteps;
      cdf[static_cast<std::size_t>(i)] = 0.5 * std::erfc(-z / std::sqrt(2.0));
      gauss[static_cast<std::size_t>(i)] = std::exp(-0.5 * z * z);
    }
  }
  static double lookup(const std::array<double, kTableSize>& t, double z, double below,
                       double above) {
    if (!(z > -kTableRange)) return below;
    if (!(z < kTableRange)) return above;
    const double f = (z + kTableRange) * kTableSteps;
    const int i = static_cast<int>(f);
    const double r = f - i;
    return t[static_cast<std::size_t>(i)] +
           r * (t[static_cast<std::size_t>(i) + 1] - t[static_cast<std::size_t>(i)]);
  }
  double phi(double z) const { return lookup(cdf, z, 0.0, 1.0); }
  double normal(double z) const { return lookup(gauss, z, 0.0, 0.0); }  // exp(−z²/2)
};

const NormalTables& tables() {
  static const NormalTables t;
  return t;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  double med = v[m];
  if (v.size() % 2 == 0) med = 0.5 * (med + *std::max_element(v.begin(), v.begin() + m));
  return med;
}

// Eigen-decomposition of a symmetric 2×2 [[xx, xy], [xy, yy]]: λ₁ ≥ λ₂ and λ₁'s direction.
struct Eigen2 {
  double major = 0, minor = 0, angle = 0;
};
Eigen2 eigen2(double xx, double xy, double yy) {
  const double tr = xx + yy, det = xx * yy - xy * xy;
  const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  return {0.5 * tr + disc, 0.5 * tr - disc, 0.5 * std::atan2(2 * xy, xx - yy)};
}

// Sum of k² for k = a..b (b ≥ a − 1), in double.
double sum_squares(double a, double b) {
  auto s = [](double k) { return k * (k + 1) * (2 * k + 1) / 6; };
  return s(b) - s(a - 1);
}

// L of a component's pixel mask (unit weights), px: √(12(λ₁ − λ₂)); per run in closed form.
double mask_length(const Component& c) {
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  for (const PixelRun& r : c.runs) {
    const double a = r.x0 - c.x_min, b = r.x1 - 1 - c.x_min, y = r.y - c.y_min;
    const double k = b - a + 1;
    const double rx = 0.5 * k * (a + b);
    n += k;
    sx += rx;
    sy += k * y;
    sxx += sum_squares(a, b);
    syy += k * y * y;
    sxy += y * rx;
  }
  if (n < 2) return 0;
  const double mx = sx / n, my = sy / n;
  const Eigen2 e = eigen2(sxx / n - mx * mx, sxy / n - mx * my, syy / n - my * my);
  return std::sqrt(std::max(0.0, 12 * (e.major - e.minor)));
}

// Intensity-weighted moments of a component's pixels (background-subtracted, negatives 0).
bool reference_moments(const Image& image, const Component& c, StreakReference& ref) {
  double s = 0, sx = 0, sy = 0;
  for (const PixelRun& r : c.runs) {
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * image.width;
    for (int x = r.x0; x < r.x1; ++x) {
      const double v = std::max(0.0, row[x] - c.background);
      s += v;
      sx += v * x;
      sy += v * r.y;
    }
  }
  if (!(s > 0)) return false;
  ref.x = sx / s;
  ref.y = sy / s;
  double mxx = 0, mxy = 0, myy = 0;
  for (const PixelRun& r : c.runs) {
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * image.width;
    const double dy = r.y - ref.y;
    for (int x = r.x0; x < r.x1; ++x) {
      const double v = std::max(0.0, row[x] - c.background);
      const double dx = x - ref.x;
      mxx += v * dx * dx;
      mxy += v * dx * dy;
      myy += v * dy * dy;
    }
  }
  mxx /= s;
  mxy /= s;
  myy /= s;
  const Eigen2 e = eigen2(mxx, mxy, myy);
  ref.sigma = std::sqrt(std::max(0.0, e.minor));
  ref.axx = mxx - e.minor;
  ref.axy = mxy;
  ref.ayy = myy - e.minor;
  ref.length = std::sqrt(std::max(0.0, 12 * (e.major - e.minor)));
  return std::isfinite(ref.x) && std::isfinite(ref.y) && std::isfinite(ref.length) &&
         std::isfinite(ref.axx) && std::isfinite(ref.axy) && std::isfinite(ref.ayy) &&
         std::isfinite(ref.sigma) && ref.sigma > 0;
}

// Pixel extent [lo, hi] of a component along u, from the origin (ox, oy): each run's ends.
void along_extent(const Component& c, double ox, double oy, double ux, double uy, double& lo,
                  double& hi) {
  for (const PixelRun& r : c.runs) {
    const double dy = (r.y - oy) * uy;
    const double a0 = (r.x0 - ox) * ux + dy, a1 = (r.x1 - 1 - ox) * ux + dy;
    lo = std::min({lo, a0, a1});
    hi = std::max({hi, a0, a1});
  }
}

int find_root(std::vector<int>& parent, int i) {
  while (parent[static_cast<std::size_t>(i)] != i) {
    parent[static_cast<std::size_t>(i)] =
        parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
    i = parent[static_cast<std::size_t>(i)];
  }
  return i;
}

}  // namespace

double LocalStreak::angle() const {
  double a = std::atan2(uy, ux);
  if (a > M_PI / 2) a -= M_PI;
  if (a <= -M_PI / 2) a += M_PI;
  return a;
}

LocalStreak StreakField::at(double x, double y, int neighbours) const {
  LocalStreak s;
  s.sigma = sigma > 0 ? sigma : 1;
  s.length = length;
  if (references.empty()) return s;
  const std::size_t k =
      std::min(references.size(), static_cast<std::size_t>(std::max(1, neighbours)));
  std::vector<std::pair<double, std::size_t>> near(references.size());
  for (std::size_t i = 0; i < references.size(); ++i)
    near[i] = {std::hypot(references[i].x - x, references[i].y - y), i};
  std::partial_sort(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(k), near.end());
  auto mean_of = [&](double ref_angle, bool filter) {
    double xx = 0, xy = 0, yy = 0;
    int n = 0;
    for (std::size_t j = 0; j < k; ++j) {
      const StreakReference& r = references[near[j].second];
      if (filter) {
        double d = std::fabs(0.5 * std::atan2(2 * r.axy, r.axx - r.ayy) - ref_angle);
        d = std::fmod(d, M_PI);
        if (std::min(d, M_PI - d) > 15.0 * M_PI / 180) continue;
      }
      xx += r.axx;
      xy += r.axy;
      yy += r.ayy;
      ++n;
    }
    return std::array<double, 4>{xx, xy, yy, static_cast<double>(n)};
  };
  std::array<double, 4> m = mean_of(0, false);
  Eigen2 e = eigen2(m[0], m[1], m[2]);
  const std::array<double, 4> f = mean_of(e.angle, true);
  if (f[3] >= 1) {
    m = f;
    e = eigen2(m[0], m[1], m[2]);
  }
  s.ux = std::cos(e.angle);
  s.uy = std::sin(e.angle);
  s.length = std::sqrt(std::max(0.0, 12 * (e.major - e.minor) / m[3]));
  return s;
}

StreakField measure_streak_field(const Image& image, const std::vector<Component>& components,
                                 const StreakFragmentOptions& o) {
  StreakField field;
  if (!o.enabled || o.max_references < 1) return field;
  std::vector<int> refs;
  for (std::size_t i = 0; i < components.size(); ++i) {
    const Component& c = components[i];
    if (c.detection_snr >= o.reference_snr && !c.saturated && !c.touches_edge)
      refs.push_back(static_cast<int>(i));
  }
  if (static_cast<int>(refs.size()) < o.min_references) return field;
  if (static_cast<int>(refs.size()) > o.max_references) {
    std::nth_element(refs.begin(), refs.begin() + o.max_references, refs.end(), [&](int a, int b) {
      return components[static_cast<std::size_t>(a)].detection_snr >
             components[static_cast<std::size_t>(b)].detection_snr;
    });
    refs.resize(static_cast<std::size_t>(o.max_references));
  }
  // The gate: pixel masks, no pixel read. A mask is at least as long as the streak's
  // intensity moments say (it is cut at a fraction of the peak, flat inside).
  std::vector<double> lengths;
  lengths.reserve(refs.size());
  for (int i : refs) lengths.push_back(mask_length(components[static_cast<std::size_t>(i)]));
  field.mask_length = median(lengths);
  if (!(field.mask_length >= o.min_length_sigma * 1.0)) return field;
  // Intensity moments.
  std::vector<StreakReference> measured;
  for (int i : refs) {
    StreakReference r;
    if (reference_moments(image, components[static_cast<std::size_t>(i)], r)) measured.push_back(r);
  }
  if (static_cast<int>(measured.size()) < o.min_references) return field;
  std::vector<double> len, sig;
  for (const StreakReference& r : measured) len.push_back(r.length), sig.push_back(r.sigma);
  const double l_med = median(len), s_med = median(sig);
  field.length = l_med;
  field.sigma = s_med;
  if (!(l_med >= o.min_length_sigma * s_med)) return field;
  for (const StreakReference& r : measured)
    if (std::fabs(r.length - l_med) <= 0.4 * l_med) field.references.push_back(r);
  if (static_cast<int>(field.references.size()) < o.min_references) {
    field.references.clear();
    return field;
  }
  field.streaked = true;
  return field;
}

StreakCentroid streak_weighted_centroid(const Image& image, double x0, double y0,
                                        const LocalStreak& st, double background,
                                        double pixel_noise, double level_error, double gain,
                                        const StreakFragmentOptions& o) {
  StreakCentroid out;
  const NormalTables& tab = tables();
  const double s = st.sigma > 0 ? st.sigma : 1.0, half = 0.5 * st.length;
  const double inv_s = 1 / s;
  const double reach_a = half + 3 * s, reach_t = 3 * s;
  // Bounding box half-sizes of the rotated rectangle |a| ≤ reach_a, |t| ≤ reach_t.
  const double bx = reach_a * std::fabs(st.ux) + reach_t * std::fabs(st.uy);
  const double by = reach_a * std::fabs(st.uy) + reach_t * std::fabs(st.ux);
  double x = x0, y = y0;
  auto box = [&](double cx, double cy, int& xa, int& xb, int& ya, int& yb) {
    xa = std::max(0, static_cast<int>(std::floor(cx - bx)));
    xb = std::min(image.width - 1, static_cast<int>(std::ceil(cx + bx)));
    ya = std::max(0, static_cast<int>(std::floor(cy - by)));
    yb = std::min(image.height - 1, static_cast<int>(std::ceil(cy + by)));
  };
  bool converged = false;
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(st.ux) || !std::isfinite(st.uy) ||
      !std::isfinite(half) || !std::isfinite(s))
    return out;
  for (int it = 0; it < o.max_iterations; ++it) {
    out.iterations = it + 1;
    if (!std::isfinite(x) || !std::isfinite(y)) return out;  // overflowing pixel sums
    int xa, xb, ya, yb;
    box(x, y, xa, xb, ya, yb);
    // Σ W I, Σ W I a, Σ W I t, and the derivatives of the last two with the centre
    // (−∂G_a/∂c_a = Σ I (W + a ∂W/∂a), −∂G_t/∂c_t = Σ W I (1 − t²/s²)) for a Newton step.
    double sw = 0, sa = 0, st_ = 0, ga = 0, gt = 0;
    for (int py = ya; py <= yb; ++py) {
      const float* row = image.data.data() + static_cast<std::size_t>(py) * image.width;
      const double dy = py - y;
      for (int px = xa; px <= xb; ++px) {
        const double dx = px - x;
        const double a = dx * st.ux + dy * st.uy, t = -dx * st.uy + dy * st.ux;
        if (std::fabs(a) > reach_a || std::fabs(t) > reach_t) continue;
        const float raw = row[px];
        if (!std::isfinite(raw)) continue;
        const double zp = (a + half) * inv_s, zm = (a - half) * inv_s;
        const double g = tab.normal(t * inv_s);
        const double i = raw - background;
        const double v = (tab.phi(zp) - tab.phi(zm)) * g * i;
        sw += v;
        sa += v * a;
        st_ += v * t;
        ga += v + a * (tab.normal(zp) - tab.normal(zm)) * kInvSqrt2Pi * inv_s * g * i;
        gt += v * (1 - t * t * inv_s * inv_s);
      }
    }
    if (!(sw > 0)) return out;
    // The plain step (the weighted centre) moves half the remaining offset per iteration;
    // the Newton step, where the derivative is well conditioned, converges in a few, and is
    // bounded by 3 plain steps.
    auto step = [&](double num, double deriv) {
      const double plain = num / sw;
      if (!(deriv > 0.25 * sw)) return plain;
      const double newton = num / deriv;
      return std::clamp(newton, -3 * std::fabs(plain), 3 * std::fabs(plain));
    };
    const double da = step(sa, ga), dt = step(st_, gt);
    x += da * st.ux - dt * st.uy;
    y += da * st.uy + dt * st.ux;
    if (std::hypot(x - x0, y - y0) > st.length + 6 * s) return out;  // runaway
    if (std::hypot(da, dt) < o.tolerance_px) {
      converged = true;
      break;
    }
  }
  if (!converged) return out;
  // Flux, and the uncertainty through the fixed point G(c) = Σ W_i(c) I_i (r_i − c) = 0
  // (along: ∂G_a/∂c_a = −Σ I_i (W_i + a_i ∂W_i/∂a); across: Σ W_i I_i (t_i²/s² − 1)).
  int xa, xb, ya, yb;
  box(x, y, xa, xb, ya, yb);
  double flux = 0, ga = 0, gt = 0, va = 0, vt = 0, la = 0, lt = 0;
  const double noise2 = pixel_noise * pixel_noise;
  const double inv_sqrt2pi = 1 / std::sqrt(2 * M_PI);
  for (int py = ya; py <= yb; ++py) {
    const float* row = image.data.data() + static_cast<std::size_t>(py) * image.width;
    const double dy = py - y;
    for (int px = xa; px <= xb; ++px) {
      const double dx = px - x;
      const double a = dx * st.ux + dy * st.uy, t = -dx * st.uy + dy * st.ux;
      if (std::fabs(a) > reach_a || std::fabs(t) > reach_t) continue;
      const float raw = row[px];
      if (!std::isfinite(raw)) continue;
      const double v = raw - background;
      const double g = tab.normal(t * inv_s);
      const double pa = tab.phi((a + half) * inv_s) - tab.phi((a - half) * inv_s);
      const double dpa =
          (tab.normal((a + half) * inv_s) - tab.normal((a - half) * inv_s)) * inv_sqrt2pi * inv_s;
      const double w = pa * g;
      flux += v;
      ga += v * (w + a * dpa * g);
      gt += w * v * (t * t * inv_s * inv_s - 1);
      const double var = noise2 + (gain > 0 && v > 0 ? v / gain : 0.0);
      va += w * w * a * a * var;
      vt += w * w * t * t * var;
      la += w * a;
      lt += w * t;
    }
  }
  const double lev2 = level_error * level_error;
  va += lev2 * la * la;
  vt += lev2 * lt * lt;
  if (!(ga != 0) || !(gt != 0)) return out;
  out.ok = true;
  out.x = x;
  out.y = y;
  out.flux = flux;
  out.sigma_xy = std::sqrt(0.5 * (va / (ga * ga) + vt / (gt * gt)));
  return out;
}

std::vector<std::vector<int>> group_streak_fragments(const std::vector<Component>& components,
                                                     const std::vector<double>& cx,
                                                     const std::vector<double>& cy,
                                                     const StreakField& field,
                                                     const StreakFragmentOptions& o) {
  const int n = static_cast<int>(components.size());
  std::vector<int> parent(static_cast<std::size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  if (field.streaked) {
    // Candidates sorted by x; a pair is tested when the centres are within reach.
    std::vector<int> order;
    for (int i = 0; i < n; ++i)
      if (!components[static_cast<std::size_t>(i)].saturated) order.push_back(i);
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return cx[static_cast<std::size_t>(a)] < cx[static_cast<std::size_t>(b)];
    });
    const double max_length = 1.5 * field.length + 2 * o.length_slack_sigma * field.sigma + 1;
    for (std::size_t p = 0; p < order.size(); ++p) {
      const int i = order[p];
      const std::size_t ui = static_cast<std::size_t>(i);
      for (std::size_t q = p + 1; q < order.size(); ++q) {
        const int j = order[q];
        const std::size_t uj = static_cast<std::size_t>(j);
        if (cx[uj] - cx[ui] > max_length) break;
        const double dx = cx[uj] - cx[ui], dy = cy[uj] - cy[ui];
        if (std::hypot(dx, dy) > max_length) continue;
        const LocalStreak st =
            field.at(0.5 * (cx[ui] + cx[uj]), 0.5 * (cy[ui] + cy[uj]), o.neighbours);
        const double t = -dx * st.uy + dy * st.ux;
        if (std::fabs(t) > o.across_tolerance_sigma * st.sigma) continue;
        double lo = INFINITY, hi = -INFINITY;
        along_extent(components[ui], cx[ui], cy[ui], st.ux, st.uy, lo, hi);
        along_extent(components[uj], cx[ui], cy[ui], st.ux, st.uy, lo, hi);
        const double limit = st.length + 2 * o.length_slack_sigma * st.sigma + 1;
        if (hi - lo + 1 > limit) continue;
        const int ri = find_root(parent, i), rj = find_root(parent, j);
        if (ri != rj) parent[static_cast<std::size_t>(std::max(ri, rj))] = std::min(ri, rj);
      }
    }
  }
  std::vector<std::vector<int>> groups;
  std::vector<int> group_of(static_cast<std::size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    const int r = find_root(parent, i);
    if (group_of[static_cast<std::size_t>(r)] < 0) {
      group_of[static_cast<std::size_t>(r)] = static_cast<int>(groups.size());
      groups.emplace_back();
    }
    groups[static_cast<std::size_t>(group_of[static_cast<std::size_t>(r)])].push_back(i);
  }
  // A group longer than one streak as a whole (a chain of pairwise merges): left apart.
  std::vector<std::vector<int>> out;
  out.reserve(groups.size());
  for (std::vector<int>& g : groups) {
    if (g.size() == 1) {
      out.push_back(std::move(g));
      continue;
    }
    double sx = 0, sy = 0;
    for (int i : g) sx += cx[static_cast<std::size_t>(i)], sy += cy[static_cast<std::size_t>(i)];
    sx /= static_cast<double>(g.size());
    sy /= static_cast<double>(g.size());
    const LocalStreak st = field.at(sx, sy, o.neighbours);
    double lo = INFINITY, hi = -INFINITY, tlo = INFINITY, thi = -INFINITY;
    for (int i : g) {
      along_extent(components[static_cast<std::size_t>(i)], sx, sy, st.ux, st.uy, lo, hi);
      const double t = -(cx[static_cast<std::size_t>(i)] - sx) * st.uy +
                       (cy[static_cast<std::size_t>(i)] - sy) * st.ux;
      tlo = std::min(tlo, t);
      thi = std::max(thi, t);
    }
    const double limit = st.length + 2 * o.length_slack_sigma * st.sigma + 1;
    if (hi - lo + 1 <= limit && thi - tlo <= o.across_tolerance_sigma * st.sigma) {
      out.push_back(std::move(g));
    } else {
      for (int i : g) out.push_back({i});
    }
  }
  std::sort(out.begin(), out.end(),
            [](const std::vector<int>& a, const std::vector<int>& b) { return a[0] < b[0]; });
  return out;
}

bool streak_explains_maxima(const Image& image, const Component& c, double cx, double cy,
                            const LocalStreak& st, double sigma_k, double min_separation,
                            const StreakFragmentOptions& o) {
  if (along_extent_px(c, st.ux, st.uy) > st.length + 2 * o.length_slack_sigma * st.sigma + 1)
    return false;
  const double h_min = sigma_k * c.noise;
  for (const PixelRun& r : c.runs)
    for (int x = r.x0; x < r.x1; ++x) {
      const float v = image.at(x, r.y);
      if (!(v - c.background >= h_min)) continue;
      if (std::hypot(x - c.peak_x, r.y - c.peak_y) < min_separation) continue;
      bool is_max = true;  // detection.h's local maximum (ties: the first in raster order)
      for (int dy = -1; dy <= 1 && is_max; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const int u = x + dx, w = r.y + dy;
          if (u < 0 || w < 0 || u >= image.width || w >= image.height) continue;
          const float n = image.at(u, w);
          if (n > v || (n == v && (dy < 0 || (dy == 0 && dx < 0)))) {
            is_max = false;
            break;
          }
        }
      if (!is_max) continue;
      const double a = (x - cx) * st.ux + (r.y - cy) * st.uy;
      const double t = -(x - cx) * st.uy + (r.y - cy) * st.ux;
      if (std::fabs(t) > o.across_tolerance_sigma * st.sigma ||
          std::fabs(a) > 0.5 * st.length + st.sigma)
        return false;
    }
  return true;
}

double along_extent_px(const Component& c, double ux, double uy) {
  double lo = INFINITY, hi = -INFINITY;
  along_extent(c, c.x_min, c.y_min, ux, uy, lo, hi);
  return c.runs.empty() ? 0.0 : hi - lo + 1;
}

Component merge_components(const std::vector<Component>& components,
                           const std::vector<int>& group) {
  Component m = components[static_cast<std::size_t>(group[0])];
  if (group.size() == 1) return m;
  std::size_t brightest = static_cast<std::size_t>(group[0]);
  m.runs.clear();
  m.pixels = 0;
  for (int gi : group) {
    const Component& c = components[static_cast<std::size_t>(gi)];
    if (c.peak_value > components[brightest].peak_value) brightest = static_cast<std::size_t>(gi);
    m.runs.insert(m.runs.end(), c.runs.begin(), c.runs.end());
    m.pixels += c.pixels;
    m.x_min = std::min(m.x_min, c.x_min);
    m.x_max = std::max(m.x_max, c.x_max);
    m.y_min = std::min(m.y_min, c.y_min);
    m.y_max = std::max(m.y_max, c.y_max);
    m.touches_edge = m.touches_edge || c.touches_edge;
    m.blended = m.blended || c.blended;
    m.detection_snr = std::max(m.detection_snr, c.detection_snr);
  }
  const Component& b = components[brightest];
  m.peak_x = b.peak_x;
  m.peak_y = b.peak_y;
  m.peak_value = b.peak_value;
  m.background = b.background;
  m.noise = b.noise;
  m.pixel_noise = b.pixel_noise;
  m.level_error = b.level_error;
  std::sort(m.runs.begin(), m.runs.end(), [](const PixelRun& a, const PixelRun& b2) {
    return a.y != b2.y ? a.y < b2.y : a.x0 < b2.x0;
  });
  return m;
}

}  // namespace startrail
