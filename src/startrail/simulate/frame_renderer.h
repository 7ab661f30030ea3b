#pragma once
// The star sensor imaging simulator: one frame of a scenario at a time.
//
// For every star of the catalog near the field (V < mag_limit) and every sub-step of the
// exposure, the star's apparent direction (catalog position at the scenario's epoch,
// optionally aberrated by the Earth's + satellite's velocity at the frame time) is rotated
// with the attitude AT THAT INSTANT and projected with the camera model (distortion
// included), so the smear follows the true curved path. The number of sub-steps K is chosen
// per frame so that consecutive positions of the fastest star are ≤ max_substep_px apart
// (estimated from 17 samples per star). The Gaussian PSF is integrated over each pixel's
// area at each sub-step (psf_render.h). With a rolling shutter each star's whole exposure
// is delayed by y·line_time_s, y its row (the row spread within one star's box is ignored:
// ≤ box height × line time).
//
// Truth (pixel convention of DESIGN.md, centre of the top-left pixel = (0, 0)):
//  x_mid, y_mid  the star's position at the frame time (mid-exposure of row 0) — no
//                rolling-shutter delay: this is where a perfect instantaneous sensor sees it
//  x_avg, y_avg  the exposure-averaged position of the imaged path (incl. the row delay),
//                by 3-point Gauss–Legendre per sub-step panel; for constant flux this is the
//                photon-weighted mean, the centroid a noise-free image gives
//  photons       expected photo-electrons of the whole PSF over the exposure
// A star is listed when (x_avg, y_avg) lies inside the image ([−½, W−½] × [−½, H−½]);
// stars just outside are still rendered (their light spills in).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "startrail/catalog/star_catalog.h"
#include "startrail/geometry/time.h"
#include "startrail/image/image.h"
#include "startrail/simulate/attitude_profile.h"
#include "startrail/simulate/scenario.h"

namespace startrail {

struct StarTruth {
  int frame = 0;
  long long hip = 0;
  double vmag = 0;
  double x_mid = 0, y_mid = 0;  // at the frame time, px
  double x_avg = 0, y_avg = 0;  // exposure average, px
  double photons = 0;           // expected photo-electrons over the exposure
  double peak_e = 0;            // this star's noise-free peak pixel, electrons (unsaturated)
  double smear_px = 0;          // distance between the exposure's start and end positions
  double smear_angle = 0;       // direction start → end, radians from +x toward +y
  double row_delay_s = 0;       // rolling-shutter delay of the star's exposure (0: global)
};

struct FrameTruth {
  int frame = 0;
  double time_s = 0;     // seconds after start_utc, mid-exposure (row 0)
  std::string date_utc;  // ISO 8601 of time_s
  Eigen::Quaterniond attitude = Eigen::Quaterniond::Identity();  // inertial→sensor at time_s
  Eigen::Vector3d omega_sensor = Eigen::Vector3d::Zero();        // angular velocity, sensor, rad/s
  Eigen::Vector3d boresight_inertial = Eigen::Vector3d::UnitZ();
  int stars = 0;               // stars listed in the truth
  int substeps = 0;            // K used for this frame
  double max_smear_px = 0;     // largest smear of the listed stars
  double background_e = 0;     // mean sky + dark electrons per pixel
  double noise_sigma_adu = 0;  // snr mode: white noise σ; otherwise background noise σ
};

class FrameRenderer {
 public:
  // `catalog` is used as given (its epoch should be near the scenario's; create() does it).
  // Validates the config.
  FrameRenderer(ScenarioConfig config, StarCatalog catalog);
  // Loads the Stellarium catalog (config.catalog_dir or the default) to mag_limit and
  // propagates it to the scenario's epoch.
  static FrameRenderer create(const ScenarioConfig& config);

  const ScenarioConfig& config() const { return config_; }
  const StarCatalog& catalog() const { return catalog_; }
  const AttitudeProfile& attitude() const { return profile_; }
  // Mean sky + dark electrons per pixel over the exposure.
  double background_e() const { return background_e_; }

  // Truth without rendering: frame data and the stars listed in it (stars' peak_e from
  // their stamps).
  FrameTruth frame_truth(int frame, std::vector<StarTruth>* stars = nullptr) const;
  // Expected star signal, electrons per pixel (no background, no noise).
  Image render_signal(int frame, std::vector<StarTruth>* stars = nullptr,
                      FrameTruth* truth = nullptr) const;
  // The frame as the sensor delivers it: ADU with noise per config.noise (seeded by
  // (config.seed, frame)), FrameInfo filled (time, date, exposure, attitude, saturation).
  Image render(int frame, std::vector<StarTruth>* stars = nullptr,
               FrameTruth* truth = nullptr) const;

 private:
  struct Track;
  FrameTruth compute(int frame, bool with_signal, Image* signal,
                     std::vector<StarTruth>* stars) const;
  double frame_noise_sigma_adu(const std::vector<StarTruth>& stars, const Image* signal) const;

  ScenarioConfig config_;
  StarCatalog catalog_;
  AttitudeProfile profile_;
  double background_e_ = 0;
  double start_jd_ = 0;
  UtcTime start_utc_;
};

// Convenience for tests of other stages: renders frame `frame` of `config` with `catalog`.
Image render_frame(const ScenarioConfig& config, const StarCatalog& catalog, int frame,
                   std::vector<StarTruth>* truth = nullptr);

}  // namespace startrail
