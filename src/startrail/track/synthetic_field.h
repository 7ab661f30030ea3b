#pragma once
// Synthetic star points with truth, for testing and benchmarking the tracker without the
// full simulator: a rigidly rotating pinhole sensor (stars move on small circles about the
// rotation axis, i.e. on conics in the image), stars entering and leaving the field,
// Gaussian centroid noise, missed detections, false points at random positions, and one
// extra moving source that crosses a star's path (a satellite, say). The `hip` column of
// every point is its truth id: 1, 2, ... for stars, kCrossingHip for the crossing source,
// 0 for false points. Same options (seed included) → identical points.
#include <cstdint>
#include <vector>

#include "startrail/core/star_point.h"

namespace startrail {

inline constexpr long long kCrossingHip = 900001;

struct SyntheticFieldOptions {
  int width = 1024, height = 1024;  // field, px
  double focal_px = 2886.67;        // 43.3 mm / 15 µm (the paper's sensor)
  int frames = 200;
  double frame_rate_hz = 10.0;
  double mean_stars_in_field = 30.0;  // star density, expressed per field of view
  double step_px = 3.0;               // image motion at the centre per frame, px
  // Rotation axis in the sensor frame at t = 0 (normalised internally): mostly across the
  // boresight with a roll component, so the paths curve and speeds vary over the field.
  double axis_x = 0.3, axis_y = 1.0, axis_z = 0.25;
  double noise_px = 0.2;                // Gaussian centroid noise per axis, px
  double miss_probability = 0.05;       // each star point is dropped with this probability
  double false_points_per_frame = 2.0;  // Poisson mean of uniformly placed false points
  bool crossing = true;                 // add the crossing source
  double crossing_speed_px = 2.5;       // its speed relative to the star it crosses, px/frame
  double blend_distance_px = 1.5;       // closer than this, the two give one (blended) point
  std::uint64_t seed = 1;
};

std::vector<StarPoint> make_synthetic_field(const SyntheticFieldOptions& options = {});

}  // namespace startrail
