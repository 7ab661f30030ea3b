// Scenario presets (see scenario.h for what each one is meant to reproduce).
#include <fmt/format.h>

#include <Eigen/Geometry>
#include <cmath>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"
#include "startrail/simulate/scenario.h"

namespace startrail {
namespace {

double jd_of(const char* iso) { return julian_date_from_utc(parse_iso8601(iso)); }

// The paper's sensor (Sensors 2018, 18, 4259, §3.1): f = 43.3 mm, 15 µm pixels,
// 1024 × 1024, stars to magnitude 6, Gaussian white noise at 5 dB; ZY-3-like Earth-pointing
// orbit. The orbit's elements are given at 00:00 UTC of the date; `start` sets the orbit
// phase (and so the sky) of frame 0. Geometry, frames and SNR definition: set by the caller.
ScenarioConfig paper_sensor(const char* name, const char* epoch, const char* start) {
  ScenarioConfig c;
  c.name = name;
  c.seed = 1;
  c.start_utc = start;
  c.camera = CameraModel{};  // 43.3 mm, 0.015 mm, 1024 × 1024, centred principal point
  c.photometry = PhotometryOptions{};
  c.imaging.frames = 240;
  c.imaging.frame_rate_hz = 1.0;
  c.imaging.exposure_s = 0.1;
  c.imaging.psf_sigma_px = 1.0;
  c.imaging.mag_limit = 6.0;
  c.imaging.aberration = true;
  c.noise.mode = NoiseMode::kSnr;
  c.noise.snr_db = 5.0;
  c.noise.snr_reference = SnrReference::kMeanPeak;
  // Headroom for σ ≈ 0.56 × the mean star peak below the bias, and the full well above it.
  c.sensor.gain_e_per_adu = 2.0;
  c.sensor.bias_adu = 10000;
  c.sensor.bit_depth = 16;
  c.sensor.full_well_e = 100000;
  c.orbit = zy3_like_orbit(jd_of(epoch));
  c.attitude = AttitudeProfileOptions{};  // Earth-pointing, sensor 45° from zenith
  c.attitude.seed = c.seed;
  return c;
}

// The paper's geometry (see scenario.h, kPaperAxisAngleDeg): the boresight
// kPaperAxisAngleDeg from body +y (the −orbit-normal side, away from the Sun of the 10:30
// orbit), tilted from it towards the zenith, then rolled about the boresight so the rotation
// axis projects up and right of the image as the paper's arcs require; 300 frames at 1 Hz
// (arcs of 250–560 px); white noise at 5 dB as MATLAB's awgn(…, 'measured') on the
// background-free star image (simulate/README.md, "Noise modes").
ScenarioConfig paper_geometry(ScenarioConfig c) {
  c.attitude.body_to_sensor = paper_mounting(kPaperAxisAngleDeg, kPaperAxisRollDeg);
  c.imaging.frames = 300;
  c.noise.snr_reference = SnrReference::kImagePower;
  return c;
}

}  // namespace

Eigen::Quaterniond paper_mounting(double axis_angle_deg, double roll_deg) {
  if (!std::isfinite(axis_angle_deg) || !std::isfinite(roll_deg) || axis_angle_deg <= 0 ||
      axis_angle_deg >= 90) {
    throw Error(
        fmt::format("paper_mounting: axis angle {} deg must be in (0, 90), roll {} deg finite",
                    axis_angle_deg, roll_deg));
  }
  const Eigen::Quaterniond tilt = star_sensor_mounting(90.0 - axis_angle_deg, 90.0);
  const Eigen::Quaterniond roll(Eigen::AngleAxisd(roll_deg * kDegToRad, Eigen::Vector3d::UnitZ()));
  return (roll * tilt).normalized();
}

std::vector<std::string> preset_names() {
  return {"paper", "paper-0702", "paper-0712", "paper-flat", "zy3-physical"};
}

ScenarioConfig scenario_preset(const std::string& name) {
  ScenarioConfig c;
  if (name == "paper") {
    c = paper_geometry(paper_sensor("paper", "2016-06-22T00:00:00Z", "2016-06-22T10:00:00Z"));
  } else if (name == "paper-0702") {
    c = paper_geometry(paper_sensor("paper-0702", "2016-07-02T00:00:00Z", "2016-07-02T03:17:00Z"));
  } else if (name == "paper-0712") {
    c = paper_geometry(paper_sensor("paper-0712", "2016-07-12T00:00:00Z", "2016-07-12T05:41:00Z"));
  } else if (name == "paper-flat") {
    // The geometry `paper` had before: boresight 45° from the zenith, 67° above the limb;
    // arcs of 2,500–3,800 px radius, nearly horizontal; SNR as the mean star peak.
    c = paper_sensor("paper-flat", "2016-06-22T00:00:00Z", "2016-06-22T10:00:00Z");
  } else if (name == "zy3-physical") {
    c = paper_sensor("zy3-physical", "2016-07-02T00:00:00Z", "2016-07-02T03:17:00Z");
    c.noise.mode = NoiseMode::kPhysical;
    c.sensor.bias_adu = 1000;
    c.imaging.frame_rate_hz = 4.0;
    c.imaging.frames = 240;  // 60 s
  } else {
    std::string list;
    for (const auto& n : preset_names()) list += (list.empty() ? "" : ", ") + n;
    throw Error(fmt::format("unknown preset '{}'; valid presets: {}", name, list));
  }
  c.validate();
  return c;
}

}  // namespace startrail
