#pragma once
// ScenarioConfig: everything a simulated star sensor data set depends on — camera, optics,
// sensor, noise, imaging (frame rate, exposure, PSF, rolling shutter), orbit, attitude,
// catalog limit, star-point noise and the seed. Same config + seed → identical bytes.
//
// JSON (format "startrail.scenario", version 1): see scenario_to_json(); angles in degrees
// (slew rate deg/s, jitter arcsec), times in seconds and ISO 8601 UTC, quaternions
// [q0, q1, q2, q3] Hamilton scalar-first. Every field is optional on reading except
// "format" and "version"; missing fields keep the defaults below (for an Earth-pointing
// orbit without "orbit", the ZY-3-like orbit with epoch = start is used).
//
// Timing: frame i has time_s = i / frame_rate_hz seconds after `start_utc` and that is the
// middle of its exposure [time_s − exposure/2, time_s + exposure/2]. With a rolling shutter
// (line_time_s > 0) this is row 0's exposure; row y is exposed y·line_time_s later.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "startrail/geometry/camera.h"
#include "startrail/simulate/attitude_profile.h"
#include "startrail/simulate/noise.h"
#include "startrail/simulate/orbit.h"
#include "startrail/simulate/photometry.h"

namespace startrail {

// Physical ranges every scenario is checked against (ScenarioConfig::validate, and the
// simulate command's options), before anything is allocated or rendered. Memory: a frame is
// 4 bytes per pixel while rendered (at most 256 MiB at the largest size), and the writer
// keeps at most 512 MiB of frames in flight (dataset_writer.h).
inline constexpr int kMaxImageSidePx = 8192;
inline constexpr double kMinPsfSigmaPx = 0.1, kMaxPsfSigmaPx = 20.0;
inline constexpr double kMinSnrDb = -20.0, kMaxSnrDb = 80.0;  // noise mode snr
inline constexpr double kMinMagLimit = -2.0, kMaxMagLimit = 16.0;
inline constexpr double kMaxSlewRateDegS = 30.0;  // |extra slew|, star sensors: a few deg/s

struct ImagingOptions {
  int frames = 240;             // number of frames (≥ 1)
  double frame_rate_hz = 1.0;   // frames per second (> 0)
  double exposure_s = 0.1;      // integration time, s (> 0, ≤ frame period)
  double psf_sigma_px = 1.0;    // Gaussian PSF σ, pixels (> 0)
  double psf_box_sigmas = 5.0;  // render each star within ±this·σ of its path (≥ 3)
  double max_substep_px = 0.2;  // smear sub-steps at most this far apart, px (> 0)
  int max_substeps = 4096;      // upper bound of sub-steps per exposure (≥ 1)
  double line_time_s = 0.0;     // rolling shutter line time, s (0 = global shutter)
  double mag_limit = 6.0;       // render stars with V < mag_limit
  bool aberration = true;       // apply stellar aberration (Earth + satellite velocity)
};

// Star points without rendering (--points-only): noisy = exposure-averaged truth + Gaussian
// centroid noise, per axis along / across the smear direction, with σ from the Cramér–Rao
// bound of a pixelated Gaussian (see star_points.h) unless centroid_sigma_px > 0.
struct PointsOptions {
  double centroid_sigma_px = 0;  // fixed σ per axis, px; 0 = CRB-like formula
  double min_peak_snr = 5.0;     // keep a noisy point only if peak / σ_background ≥ this
};

struct ScenarioConfig {
  std::string name = "custom";                     // preset name or a user label
  std::uint64_t seed = 1;                          // noise and jitter seed
  std::string start_utc = "2016-07-02T03:17:00Z";  // ISO 8601 UTC of frame 0
  CameraModel camera;
  PhotometryOptions photometry;
  SensorOptions sensor;
  NoiseOptions noise;
  ImagingOptions imaging;
  KeplerianElements orbit;  // orbit elements (with their own epoch)
  KeplerOrbitOptions orbit_options;
  AttitudeProfileOptions attitude;
  PointsOptions points;
  std::string catalog_dir;  // Stellarium folder; empty = default / $STARTRAIL_CATALOG_DIR

  // Throws Error naming the field and what was expected.
  void validate() const;
  double start_jd() const;  // from start_utc
  double frame_time_s(int frame) const { return frame / imaging.frame_rate_hz; }
  double catalog_epoch_jyear() const;  // Julian epoch of start_utc
};

nlohmann::json scenario_to_json(const ScenarioConfig& c);
// `source` names the file in messages. Unknown keys are an error (they are likely typos).
ScenarioConfig scenario_from_json(const nlohmann::json& j, const std::string& source);
ScenarioConfig load_scenario(const std::filesystem::path& path);
void save_scenario(const std::filesystem::path& path, const ScenarioConfig& c);  // atomic

// The paper's geometry, from its own fitted trajectories (Eq. 3–4): the six arcs' centres of
// curvature (of the y = a'x² + b'x + c' fits, at the arcs' middles) agree within ±40 px at
// (1093, −860) px, 1490 px from the image centre towards the upper right. For a star sensor
// turning rigidly about an axis at angle α from its boresight, the stars move on small
// circles about that axis whose images near the centre have their centre of curvature at the
// axis' image, f·tan α from the centre (f = 2887 px): α = atan(1490 / 2887) = 27.3°, and the
// axis' image lies 23.0° from image "up" (−y) towards +x. An Earth-pointing satellite turns
// about its orbit normal, so the paper's data are those of a star sensor mounted with its
// boresight 27.3° from the orbit normal.
constexpr double kPaperAxisAngleDeg = 27.3;
constexpr double kPaperAxisRollDeg = 23.0;
// Body→sensor mounting with the boresight `axis_angle_deg` from body +y (= −orbit normal,
// the Earth-pointing body's rotation axis) tilted from it towards the zenith (body −z), then
// rolled about the boresight by `roll_deg` so that the image of body +y lies `roll_deg`
// from image −y towards image +x. Earth limb margin 90° + α − 68° (49° for α = 27.3° at
// 505 km); the Sun of the 10:30 orbit is on the +orbit-normal side, ≥ 90° from the boresight.
// Throws Error unless 0 < axis_angle_deg < 90 and roll_deg is finite.
Eigen::Quaterniond paper_mounting(double axis_angle_deg, double roll_deg);

// Presets (presets.cc):
//  paper        the paper's simulation: f = 43.3 mm, 15 µm pixels, 1024 × 1024, V < 6,
//               white noise at SNR 5 dB as MATLAB's awgn(img, 5, 'measured') on the
//               background-free star image (snr_reference image_power: the per-star peak
//               SNR is then ≈ 24–66 dB, see simulate/README.md), Earth-pointing ZY-3-like orbit
//               with the paper's mounting (paper_mounting above: the rotation axis 27.3° from
//               the boresight), 300 frames at 1 Hz (stars move 0.9–1.9 px/s on arcs of
//               250–560 px, radius of curvature 900–2,800 px), exposure 0.1 s, PSF σ 1 px.
//               Date 2016-06-22.
//  paper-0702   the same sensor on 2016-07-02 (like the paper's real group 0702)
//  paper-0712   the same sensor on 2016-07-12 at another orbit phase: a different sky, for
//               transferring a model fitted on paper-0702 (the paper's group 0712)
//  paper-flat   what `paper` was before: boresight 45° from the zenith (rotation axis 45° from
//               the boresight), 240 frames, SNR 5 dB as the mean star peak (mean_peak): flat,
//               nearly horizontal arcs (radius 2,500–3,800 px) and only stars brighter than
//               V ≈ 4 detectable.
//  zy3-physical the paper-flat sensor and orbit with the physical noise model (shot, dark,
//               read noise) instead of the SNR mode, 4 Hz, 60 s.
std::vector<std::string> preset_names();
// Throws Error "unknown preset 'x'; valid presets: ..." for an unknown name.
ScenarioConfig scenario_preset(const std::string& name);

}  // namespace startrail
