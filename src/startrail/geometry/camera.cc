#include "startrail/geometry/camera.h"

#include <fmt/format.h>

#include <cmath>

#include "startrail/core/error.h"

namespace startrail {

void CameraModel::validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(focal_length_mm))
    throw Error(fmt::format("camera: focal length must be positive, got {} mm", focal_length_mm));
  if (!positive(pixel_pitch_mm))
    throw Error(fmt::format("camera: pixel pitch must be positive, got {} mm", pixel_pitch_mm));
  if (width <= 0 || height <= 0)
    throw Error(fmt::format("camera: resolution must be positive, got {} x {}", width, height));
  for (double d : {k1, k2, k3, p1, p2})
    if (!std::isfinite(d)) throw Error("camera: distortion coefficients must be finite");
  if (!std::isnan(cx) && !std::isfinite(cx)) throw Error("camera: principal point must be finite");
  if (!std::isnan(cy) && !std::isfinite(cy)) throw Error("camera: principal point must be finite");
}

double CameraModel::principal_x() const { return std::isnan(cx) ? (width - 1) / 2.0 : cx; }
double CameraModel::principal_y() const { return std::isnan(cy) ? (height - 1) / 2.0 : cy; }

double CameraModel::pixel_scale_arcsec() const {
  return std::atan(1.0 / focal_px()) * 180.0 / M_PI * 3600.0;
}

double CameraModel::fov_x_deg() const {
  return 2.0 * std::atan(width / 2.0 / focal_px()) * 180.0 / M_PI;
}
double CameraModel::fov_y_deg() const {
  return 2.0 * std::atan(height / 2.0 / focal_px()) * 180.0 / M_PI;
}
double CameraModel::fov_radius_deg() const {
  double half_diag = 0.5 * std::hypot(static_cast<double>(width), static_cast<double>(height));
  // Account for an off-centre principal point and barrel/pincushion distortion generously.
  double off = std::hypot(principal_x() - (width - 1) / 2.0, principal_y() - (height - 1) / 2.0);
  return std::atan((half_diag + off) / focal_px()) * 180.0 / M_PI * (has_distortion() ? 1.1 : 1.0);
}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& p) const {
  if (!has_distortion()) return p;
  double u = p.x(), v = p.y();
  double r2 = u * u + v * v;
  double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u * u),
          v * radial + p1 * (r2 + 2 * v * v) + 2 * p2 * u * v};
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& d) const {
  if (!has_distortion()) return d;
  // Newton iterations on distort(p) = d with a numerical Jacobian: converges in a few steps
  // for the mild distortions of star sensors.
  Eigen::Vector2d p = d;
  for (int it = 0; it < 20; ++it) {
    Eigen::Vector2d r = distort(p) - d;
    if (r.norm() < 1e-15) break;
    const double h = 1e-7;
    Eigen::Matrix2d J;
    J.col(0) = (distort(p + Eigen::Vector2d(h, 0)) - distort(p - Eigen::Vector2d(h, 0))) / (2 * h);
    J.col(1) = (distort(p + Eigen::Vector2d(0, h)) - distort(p - Eigen::Vector2d(0, h))) / (2 * h);
    p -= J.inverse() * r;
  }
  return p;
}

std::optional<Eigen::Vector2d> CameraModel::project_to_pixel(const Eigen::Vector3d& v) const {
  if (!(v.z() > 0)) return std::nullopt;
  Eigen::Vector2d n = distort(Eigen::Vector2d(v.x() / v.z(), v.y() / v.z()));
  double f = focal_px();
  return Eigen::Vector2d(principal_x() + f * n.x(), principal_y() + f * n.y());
}

Eigen::Vector3d CameraModel::pixel_to_direction(const Eigen::Vector2d& pixel) const {
  double f = focal_px();
  Eigen::Vector2d d((pixel.x() - principal_x()) / f, (pixel.y() - principal_y()) / f);
  Eigen::Vector2d n = undistort(d);
  return Eigen::Vector3d(n.x(), n.y(), 1.0).normalized();
}

bool CameraModel::in_image(const Eigen::Vector2d& p, double margin) const {
  return p.x() >= -0.5 + margin && p.x() <= width - 0.5 - margin && p.y() >= -0.5 + margin &&
         p.y() <= height - 0.5 - margin;
}

}  // namespace startrail
