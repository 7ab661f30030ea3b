#include "startrail/track/synthetic_field.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <random>

#include "startrail/core/error.h"
#include "startrail/core/random.h"

namespace startrail {

std::vector<StarPoint> make_synthetic_field(const SyntheticFieldOptions& o) {
  if (o.width < 16 || o.height < 16 || o.frames < 1 || !(o.frame_rate_hz > 0) ||
      !(o.focal_px > 0) || !(o.mean_stars_in_field > 0))
    throw Error("make_synthetic_field: invalid options");
  const double dt = 1.0 / o.frame_rate_hz;
  Eigen::Vector3d axis(o.axis_x, o.axis_y, o.axis_z);
  if (axis.norm() == 0) throw Error("make_synthetic_field: rotation axis is zero");
  axis.normalize();
  // Angular rate giving step_px at the centre: the boresight moves at ω sin(angle(axis, z)).
  const double sin_az = std::sqrt(std::max(1e-6, 1.0 - axis.z() * axis.z()));
  const double omega = o.step_px / o.focal_px / sin_az / dt;  // rad/s
  const double total = omega * dt * o.frames;
  const double cx = (o.width - 1) / 2.0, cy = (o.height - 1) / 2.0;
  const double half_diag = std::atan(std::hypot(o.width, o.height) / 2.0 / o.focal_px);
  const double cap = std::min(M_PI * 0.9, half_diag + total + 0.02);
  const double field_sr = (o.width / o.focal_px) * (o.height / o.focal_px);
  const double cap_sr = 2 * M_PI * (1 - std::cos(cap));
  auto rng = make_rng(o.seed, 0);
  std::poisson_distribution<int> n_stars_dist(o.mean_stars_in_field * cap_sr / field_sr);
  const int n_stars = n_stars_dist(rng);
  // Stars uniform on the cap about the initial boresight (+z), in the sensor frame at t=0.
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<Eigen::Vector3d> stars;
  std::vector<double> flux;
  for (int i = 0; i < n_stars; ++i) {
    const double z = 1 - uni(rng) * (1 - std::cos(cap));
    const double phi = 2 * M_PI * uni(rng);
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    stars.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
    flux.push_back(1000.0 * std::pow(10.0, -0.4 * 5.0 * uni(rng)));
  }
  // The sensor turns by +ω t about the axis, so sensor-frame directions turn by −ω t.
  auto project = [&](const Eigen::Vector3d& s, double t) -> std::optional<Eigen::Vector2d> {
    const Eigen::Vector3d v = Eigen::AngleAxisd(-omega * t, axis) * s;
    if (v.z() <= 0) return std::nullopt;
    return Eigen::Vector2d(cx + o.focal_px * v.x() / v.z(), cy + o.focal_px * v.y() / v.z());
  };
  auto inside = [&](const Eigen::Vector2d& p) {
    return p.x() >= 0 && p.x() <= o.width - 1 && p.y() >= 0 && p.y() <= o.height - 1;
  };
  // The crossing source: passes through the star nearest the centre at the middle frame.
  const int k_mid = o.frames / 2;
  int cross_star = -1;
  if (o.crossing) {
    double best = 1e300;
    for (int i = 0; i < n_stars; ++i)
      if (auto p = project(stars[static_cast<std::size_t>(i)], k_mid * dt)) {
        const double d = std::hypot(p->x() - cx, p->y() - cy);
        if (d < best) {
          best = d;
          cross_star = i;
        }
      }
  }
  const Eigen::Vector2d v_rel =
      o.crossing_speed_px * Eigen::Vector2d(std::cos(0.7), std::sin(0.7));  // px/frame
  std::normal_distribution<double> noise(0.0, o.noise_px);
  std::vector<StarPoint> out;
  for (int k = 0; k < o.frames; ++k) {
    auto frng = make_rng(o.seed, static_cast<std::uint64_t>(k) + 1);
    const double t = k * dt;
    struct Src {
      Eigen::Vector2d p;
      double flux;
      long long hip;
    };
    std::vector<Src> src;
    for (int i = 0; i < n_stars; ++i)
      if (auto p = project(stars[static_cast<std::size_t>(i)], t); p && inside(*p))
        src.push_back({*p, flux[static_cast<std::size_t>(i)], i + 1});
    if (cross_star >= 0) {
      if (auto ps = project(stars[static_cast<std::size_t>(cross_star)], t)) {
        const Eigen::Vector2d p = *ps + (k - k_mid) * v_rel;
        if (inside(p)) {
          // Blend with the star when too close: one point at the flux-weighted mean.
          auto it = std::find_if(src.begin(), src.end(),
                                 [&](const Src& s) { return s.hip == cross_star + 1; });
          const double f = 500.0;
          if (it != src.end() && (it->p - p).norm() < o.blend_distance_px) {
            it->p = (it->p * it->flux + p * f) / (it->flux + f);
            it->flux += f;
            if (f > it->flux - f) it->hip = kCrossingHip;
          } else {
            src.push_back({p, f, kCrossingHip});
          }
        }
      }
    }
    for (const Src& s : src) {
      if (uni(frng) < o.miss_probability) continue;
      StarPoint sp;
      sp.frame = k;
      sp.time_s = t;
      sp.x = s.p.x() + noise(frng);
      sp.y = s.p.y() + noise(frng);
      sp.flux = s.flux;
      sp.sigma_xy = o.noise_px;
      sp.hip = s.hip;
      out.push_back(sp);
    }
    std::poisson_distribution<int> n_false(o.false_points_per_frame);
    const int nf = o.false_points_per_frame > 0 ? n_false(frng) : 0;
    for (int j = 0; j < nf; ++j) {
      StarPoint sp;
      sp.frame = k;
      sp.time_s = t;
      sp.x = uni(frng) * (o.width - 1);
      sp.y = uni(frng) * (o.height - 1);
      sp.flux = 20.0;
      sp.hip = 0;
      out.push_back(sp);
    }
  }
  return out;
}

}  // namespace startrail
