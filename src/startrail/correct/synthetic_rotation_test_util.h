#pragma once
// Test-only: star trajectories of a rigidly rotating pinhole camera (exact conics on the
// image plane), with optional white centroid noise. Truth is kept beside every point.
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "startrail/track/trajectory.h"

namespace startrail::testing {

struct RotationScene {
  double focal_px = 43.3 / 0.015;  // the paper's sensor: f = 43.3 mm, 15 µm pixels
  int width = 1024, height = 1024;
  double axis_tilt_deg = 22;     // rotation axis from the boresight (the paper's arcs)
  double axis_azimuth_deg = 35;  // direction of the tilt in the image plane
  double rate_rad_per_frame = 1.0e-3;
  int frames = 240;
  int stars = 8;
  double noise_px = 0;  // 1-σ per axis
  unsigned seed = 1;
};

struct SceneTrajectory {
  Trajectory measured;
  std::vector<double> true_x, true_y;  // per point of `measured`
};

// Rotates v about unit axis n by angle t (Rodrigues).
inline void rotate(const double n[3], double t, const double v[3], double out[3]) {
  const double c = std::cos(t), s = std::sin(t);
  const double d = n[0] * v[0] + n[1] * v[1] + n[2] * v[2];
  const double cr[3] = {n[1] * v[2] - n[2] * v[1], n[2] * v[0] - n[0] * v[2],
                        n[0] * v[1] - n[1] * v[0]};
  for (int i = 0; i < 3; ++i) out[i] = v[i] * c + cr[i] * s + n[i] * d * (1 - c);
}

// Stars placed so that their whole trajectory stays inside the image (rejection sampling):
// each trajectory holds all `frames` points.
inline std::vector<SceneTrajectory> make_rotation_scene(const RotationScene& sc) {
  const double tilt = sc.axis_tilt_deg * std::numbers::pi / 180,
               az = sc.axis_azimuth_deg * std::numbers::pi / 180;
  const double axis[3] = {std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az),
                          std::cos(tilt)};
  const double cx = 0.5 * (sc.width - 1), cy = 0.5 * (sc.height - 1);
  std::mt19937_64 rng(sc.seed);
  std::uniform_real_distribution<double> ux(0, sc.width - 1), uy(0, sc.height - 1);
  std::normal_distribution<double> noise(0, 1);
  std::vector<SceneTrajectory> out;
  for (int attempt = 0; attempt < 100000 && static_cast<int>(out.size()) < sc.stars; ++attempt) {
    // Star direction at mid-sequence from a random pixel.
    const double px = ux(rng), py = uy(rng);
    double v[3] = {(px - cx) / sc.focal_px, (py - cy) / sc.focal_px, 1};
    const double nv = std::sqrt(v[0] * v[0] + v[1] * v[1] + 1);
    for (double& c : v) c /= nv;
    SceneTrajectory st;
    st.measured.id = static_cast<int>(out.size()) + 1;
    bool inside = true;
    for (int k = 0; k < sc.frames && inside; ++k) {
      double w[3];
      rotate(axis, sc.rate_rad_per_frame * (k - sc.frames / 2), v, w);
      const double x = cx + sc.focal_px * w[0] / w[2], y = cy + sc.focal_px * w[1] / w[2];
      inside = w[2] > 0 && x > 2 && y > 2 && x < sc.width - 3 && y < sc.height - 3;
      StarPoint p;
      p.frame = k;
      p.time_s = k;
      p.x = x;
      p.y = y;
      st.measured.points.push_back(p);
      st.true_x.push_back(x);
      st.true_y.push_back(y);
    }
    if (!inside) continue;
    // Keep stars apart (distinct trajectories, distinct representative points).
    bool far = true;
    for (const auto& o : out)
      far = far && std::hypot(o.true_x[o.true_x.size() / 2] - st.true_x[st.true_x.size() / 2],
                              o.true_y[o.true_y.size() / 2] - st.true_y[st.true_y.size() / 2]) > 60;
    if (!far) continue;
    out.push_back(std::move(st));
  }
  for (auto& st : out)
    for (auto& p : st.measured.points) {
      p.x += sc.noise_px * noise(rng);
      p.y += sc.noise_px * noise(rng);
    }
  return out;
}

inline std::vector<Trajectory> measured(const std::vector<SceneTrajectory>& scene) {
  std::vector<Trajectory> t;
  for (const auto& s : scene) t.push_back(s.measured);
  return t;
}

}  // namespace startrail::testing
