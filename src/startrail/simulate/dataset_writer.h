#pragma once
// Writes a simulated data set into a folder, atomically (core/atomic_output.h
// AtomicDirectory: on any error nothing is left at the target).
//
// Files (pixel convention of DESIGN.md, quaternions Hamilton scalar-first inertial→sensor,
// times in seconds after the scenario's start_utc, UTC):
//   frame_000000.fits ...  16-bit FITS frames, header TIME_S, DATE-OBS, EXPTIME, Q0..Q3
//   frame_000000.png  ...  with png = true: 16-bit grey PNG of the same values
//   truth_frames.csv       frame,time_s,date_utc,q0,q1,q2,q3,wx,wy,wz,boresight_ra_deg,
//                          boresight_dec_deg,stars,substeps,max_smear_px,background_e,
//                          noise_sigma_adu            (w: sensor-frame angular velocity, rad/s)
//   truth_stars.csv        frame,hip,vmag,x_mid,y_mid,x_avg,y_avg,photons,peak_e,smear_px,
//                          smear_angle_deg,row_delay_s
//   truth_frames.json, truth_stars.json   sidecars: each column's meaning and unit
//                          (format startrail.csv-metadata v1); the CSVs are plain (one header
//                          row, no comment lines)
//   scenario.json          the full configuration incl. seed (startrail.scenario v1)
//   points_true.csv, points.csv   with points_only = true instead of the frames: star points
//                          (core/star_point.h format) as described in star_points.h
#include <cstddef>
#include <filesystem>
#include <functional>

#include "startrail/simulate/frame_renderer.h"

namespace startrail {

struct DatasetOptions {
  bool png = false;          // also write PNG copies of the frames
  bool points_only = false;  // no images: truth + star points only
  unsigned threads = 0;      // rendering threads (0 = all cores)
  // Called after each frame is done (from the writing thread), e.g. for progress output.
  std::function<void(int frames_done)> progress;
};

struct DatasetSummary {
  int frames = 0;
  double stars_mean = 0;
  int stars_min = 0, stars_max = 0;
  double rate_deg_s_mean = 0;  // mean |ω| over the frames
  double smear_px_mean = 0;    // mean smear of the listed stars
  double smear_px_max = 0;
  double noise_sigma_adu_mean = 0;
  std::size_t points_true = 0, points_noisy = 0;  // points_only
  double seconds = 0;                             // wall time
};

DatasetSummary write_dataset(const FrameRenderer& renderer, const std::filesystem::path& out_dir,
                             const DatasetOptions& options = {});

}  // namespace startrail
