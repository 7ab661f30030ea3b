#pragma once
// Test and experiment support (header only, not part of the library): simulated trajectories
// with the simulator's truth, for the kinematic model's tests, benchmark and experiment.
// Stars come from a seeded random sky (no catalog files needed); points are the simulator's
// --points-only points (exposure-averaged truth + centroid noise), grouped into
// trajectories by their identity (a perfect tracker).
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "startrail/correct/corrected_point.h"
#include "startrail/geometry/rotation.h"
#include "startrail/simulate/frame_renderer.h"
#include "startrail/simulate/star_points.h"
#include "startrail/track/trajectory.h"

namespace startrail::testing {

// n stars uniform on the sphere with V ≤ vmax and counts growing ×10^0.45 per magnitude,
// like the real sky (≈ 5000 stars to V = 6 over the whole sky), V ≥ vmin; seeded.
inline StarCatalog random_sky(int n, unsigned seed, double vmin = 0.0, double vmax = 6.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  std::vector<CatalogStar> stars;
  for (int i = 0; i < n; ++i) {
    CatalogStar s;
    s.hip = i + 1;
    s.ra_deg = 360 * uni(rng);
    s.dec_deg = std::asin(2 * uni(rng) - 1) * kRadToDeg;
    s.vmag = std::max(vmin, vmax + std::log10(1 - uni(rng)) / 0.45);
    s.epoch_jyear = 2000.0;
    stars.push_back(s);
  }
  return StarCatalog::from_stars(std::move(stars));
}

struct SimulatedCase {
  std::vector<Trajectory> trajectories;  // noisy points, id = 1.., one per star
  std::vector<FrameTruth> frames;
  std::map<std::pair<int, long long>, Eigen::Vector2d> mid;  // (frame, hip) → x_mid, y_mid
  std::map<int, long long> hip_of;                           // trajectory id → hip
};

// Simulates config.imaging.frames frames; keeps stars seen in ≥ min_points frames.
// The fast-slew case of the kinematic tests and experiment: the paper's sensor pointing
// inertially and slewing at rate_deg_s, mostly across the boresight with some roll so the
// paths curve; 30 frames at 10 Hz, physical noise, centroid σ 0.05 px; line_time_s 0 for a
// global shutter.
inline ScenarioConfig slew_scenario(double rate_deg_s, double line_time_s) {
  ScenarioConfig cfg = scenario_preset("paper");
  cfg.attitude.pointing = AttitudeProfileOptions::Pointing::kInertial;
  cfg.attitude.inertial_attitude = attitude_from_pointing(40.0, 20.0, 10.0);
  cfg.attitude.body_to_sensor = Eigen::Quaterniond::Identity();
  cfg.attitude.slew_rate_body =
      Eigen::Vector3d(0.8, 0.5, 0.33).normalized() * rate_deg_s * kDegToRad;
  cfg.imaging.frame_rate_hz = 10;
  cfg.imaging.frames = 30;
  cfg.imaging.line_time_s = line_time_s;
  cfg.noise.mode = NoiseMode::kPhysical;
  cfg.points.centroid_sigma_px = 0.05;
  return cfg;
}

inline SimulatedCase simulate_case(const ScenarioConfig& config, const StarCatalog& sky,
                                   int min_points = 3) {
  FrameRenderer renderer(config, sky);
  SimulatedCase out;
  std::map<long long, std::vector<StarPoint>> by_hip;
  for (int f = 0; f < config.imaging.frames; ++f) {
    std::vector<StarTruth> stars;
    FrameTruth ft = renderer.frame_truth(f, &stars);
    for (const StarTruth& s : stars) out.mid[{f, s.hip}] = Eigen::Vector2d(s.x_mid, s.y_mid);
    FramePoints pts = simulate_points(renderer, ft, stars);
    for (const StarPoint& p : pts.noisy) by_hip[p.hip].push_back(p);
    out.frames.push_back(ft);
  }
  int id = 0;
  for (auto& [hip, pts] : by_hip) {
    if (static_cast<int>(pts.size()) < min_points) continue;
    Trajectory t;
    t.id = ++id;
    t.points = std::move(pts);
    out.hip_of[t.id] = hip;
    out.trajectories.push_back(std::move(t));
  }
  return out;
}

// Errors against the mid-exposure truth, split along / across the local direction of motion
// (from the true positions of the neighbouring frames).
struct ErrorStats {
  double rms_along = 0, rms_across = 0;  // px
  double rms_normalised = 0;             // RMS of error / sigma_corr per axis (corrected only)
  int n = 0;
};

inline ErrorStats error_stats(const SimulatedCase& c, const std::vector<CorrectedPoint>& pts,
                              bool corrected) {
  ErrorStats e;
  double sa = 0, sc = 0, sn = 0;
  int nn = 0;
  for (const CorrectedPoint& p : pts) {
    if (p.status != CorrectionStatus::kCorrected) continue;
    const long long hip = c.hip_of.at(p.trajectory);
    const int f = p.point.frame;
    auto it = c.mid.find({f, hip});
    if (it == c.mid.end()) continue;
    auto prev = c.mid.find({f - 1, hip});
    auto next = c.mid.find({f + 1, hip});
    Eigen::Vector2d dir;
    if (next != c.mid.end())
      dir = next->second - it->second;
    else if (prev != c.mid.end())
      dir = it->second - prev->second;
    else
      continue;
    if (dir.norm() < 1e-9) dir = Eigen::Vector2d::UnitX();
    dir.normalize();
    const Eigen::Vector2d at(p.x_corr, p.y_corr), raw(p.point.x, p.point.y);
    const Eigen::Vector2d err = (corrected ? at : raw) - it->second;
    const double along = err.dot(dir), across = err.x() * -dir.y() + err.y() * dir.x();
    sa += along * along;
    sc += across * across;
    ++e.n;
    if (p.sigma_corr > 0) {
      sn += err.squaredNorm() / (2 * p.sigma_corr * p.sigma_corr);
      ++nn;
    }
  }
  if (e.n) {
    e.rms_along = std::sqrt(sa / e.n);
    e.rms_across = std::sqrt(sc / e.n);
  }
  if (nn) e.rms_normalised = std::sqrt(sn / nn);
  return e;
}

}  // namespace startrail::testing
