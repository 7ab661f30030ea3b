#pragma once
// Test-only: star points of a random attitude without rendering — catalog stars projected
// with a camera, Gaussian centroid noise, a magnitude-dependent flux with scatter (so the
// brightness order is only roughly the catalog's), missing stars and false stars. Not part
// of the library (only *_test.cc include it).
#include <cmath>
#include <random>
#include <vector>

#include "startrail/catalog/star_catalog.h"
#include "startrail/core/star_point.h"
#include "startrail/geometry/camera.h"
#include "startrail/geometry/rotation.h"

namespace startrail::testing {

struct SyntheticFrameOptions {
  double centroid_sigma_px = 1.0;
  int false_stars = 2;
  double detect_vmag = 6.0;       // stars fainter are not detected
  double missing_fraction = 0.0;  // detectable stars dropped at random
  double flux_scatter_mag = 0.3;  // magnitude scatter of the measured brightness
};

struct SyntheticFrame {
  Eigen::Quaterniond q;
  std::vector<StarPoint> points;
  std::vector<long long> hip;         // per point, 0 for false stars
  std::vector<Eigen::Vector3d> unit;  // per point: the star's catalog direction (0 if false)
  int detectable = 0;                 // true stars among the points
};

inline Eigen::Quaterniond random_attitude(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0, 1);
  Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;
  return q;
}

inline SyntheticFrame synthetic_frame(const StarCatalog& cat, const CameraModel& cam,
                                      const Eigen::Quaterniond& q, int frame,
                                      const SyntheticFrameOptions& o, std::mt19937_64& rng) {
  SyntheticFrame f;
  f.q = q;
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d bore = q.conjugate() * Eigen::Vector3d::UnitZ();
  for (std::size_t i : cat.cone_search(bore, cam.fov_radius_deg() * kDegToRad, o.detect_vmag)) {
    auto px = cam.project_to_pixel(q * cat[i].unit);
    if (!px) continue;
    StarPoint p;
    p.frame = frame;
    p.x = px->x() + o.centroid_sigma_px * g(rng);
    p.y = px->y() + o.centroid_sigma_px * g(rng);
    if (!cam.in_image({p.x, p.y})) continue;
    if (u(rng) < o.missing_fraction) continue;
    p.flux = 1e5 * std::pow(10.0, -0.4 * (cat[i].vmag + o.flux_scatter_mag * g(rng)));
    p.sigma_xy = o.centroid_sigma_px;
    f.points.push_back(p);
    f.hip.push_back(cat[i].hip);
    f.unit.push_back(cat[i].unit);
    ++f.detectable;
  }
  for (int k = 0; k < o.false_stars; ++k) {
    StarPoint p;
    p.frame = frame;
    p.x = u(rng) * (cam.width - 1);
    p.y = u(rng) * (cam.height - 1);
    // False stars (hot pixels, planets, satellites) may be as bright as the brightest star.
    p.flux = 1e5 * std::pow(10.0, -0.4 * (u(rng) * 6));
    p.sigma_xy = o.centroid_sigma_px;
    f.points.push_back(p);
    f.hip.push_back(0);
    f.unit.push_back(Eigen::Vector3d::Zero());
  }
  // Shuffle: input order carries no information.
  std::vector<std::size_t> perm(f.points.size());
  for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = i;
  std::shuffle(perm.begin(), perm.end(), rng);
  SyntheticFrame s = f;
  for (std::size_t i = 0; i < perm.size(); ++i) {
    s.points[i] = f.points[perm[i]];
    s.hip[i] = f.hip[perm[i]];
    s.unit[i] = f.unit[perm[i]];
  }
  return s;
}

}  // namespace startrail::testing
