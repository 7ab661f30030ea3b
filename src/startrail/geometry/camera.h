#pragma once
// Pinhole camera with optional Brown–Conrady distortion.
//
// Conventions (DESIGN.md): pixel x to the right (columns), y down (rows); the *centre* of
// the top-left pixel is (0, 0). Camera (sensor) frame: +z along the boresight, +x along
// image x, +y along image y. An ideal pinhole maps a sensor-frame direction v to
//   x = cx + f·v_x/v_z,  y = cy + f·v_y/v_z,   f [px] = focal_length_mm / pixel_pitch_mm.
// Distortion acts on the normalised coordinates (u, v) = (v_x/v_z, v_y/v_z):
//   r² = u² + v²,  radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
//   u_d = u·radial + 2 p1 u v + p2 (r² + 2u²),  v_d = v·radial + p1 (r² + 2v²) + 2 p2 u v
#include <Eigen/Core>
#include <Eigen/LU>
#include <limits>
#include <optional>

namespace startrail {

struct CameraModel {
  double focal_length_mm = 43.3;  // paper's sensor
  double pixel_pitch_mm = 0.015;  // 15 µm
  int width = 1024;               // pixels (columns)
  int height = 1024;              // pixels (rows)
  // Principal point in pixels; NaN means the image centre ((W−1)/2, (H−1)/2).
  double cx = std::numeric_limits<double>::quiet_NaN();
  double cy = std::numeric_limits<double>::quiet_NaN();
  double k1 = 0, k2 = 0, k3 = 0;  // radial distortion (dimensionless, on normalised coords)
  double p1 = 0, p2 = 0;          // tangential distortion

  // Throws Error if focal length, pitch or size are not positive and finite.
  void validate() const;

  double focal_px() const { return focal_length_mm / pixel_pitch_mm; }
  double principal_x() const;
  double principal_y() const;
  // Angular size of one pixel at the principal point, arcseconds.
  double pixel_scale_arcsec() const;
  // Full field of view across the width / height, degrees (undistorted).
  double fov_x_deg() const;
  double fov_y_deg() const;
  // Half-angle of the cone that contains the whole image (corner), degrees.
  double fov_radius_deg() const;
  bool has_distortion() const { return k1 != 0 || k2 != 0 || k3 != 0 || p1 != 0 || p2 != 0; }

  // Sensor-frame direction (any length, v_z > 0 required) → pixel. nullopt if behind the
  // camera. The pixel may lie outside the image; see in_image().
  std::optional<Eigen::Vector2d> project_to_pixel(const Eigen::Vector3d& v_sensor) const;
  // Pixel → unit sensor-frame direction (inverts the distortion iteratively).
  Eigen::Vector3d pixel_to_direction(const Eigen::Vector2d& pixel) const;
  // Inside the image with a margin (px) from the outer edge of the border pixels.
  bool in_image(const Eigen::Vector2d& pixel, double margin = 0) const;

  // Distortion on normalised coordinates and its inverse.
  Eigen::Vector2d distort(const Eigen::Vector2d& undistorted) const;
  Eigen::Vector2d undistort(const Eigen::Vector2d& distorted) const;
};

}  // namespace startrail
