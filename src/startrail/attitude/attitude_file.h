#pragma once
// Files of the attitude stage.
//
// Camera JSON (format "startrail.camera", version 1): the pinhole + distortion model of
// geometry/camera.h, keys focal_length_mm, pixel_pitch_mm, width, height, cx, cy (null or
// absent = image centre), k1, k2, k3, p1, p2. A scenario JSON ("startrail.scenario") holds
// the same object under "camera" (read by the CLI through simulate/scenario.h).
//
// Attitude CSV (one header row, one frame a row):
//   frame,time_s,q0,q1,q2,q3,matched,status,residual_arcsec,mode,sigma_cross_arcsec,
//   sigma_roll_arcsec,focal_px,false_match_bound,points,time_ms,sigma_cross_post_arcsec,
//   sigma_roll_post_arcsec,reduced_chi2,dropped_unresolved,dropped_flagged,dropped_outliers,
//   camera_refined,cx_px,cy_px,k1,k2,k3,p1,p2,mirrored,reason
// q0..q3: Hamilton, scalar first, inertial (ICRS) → sensor (DESIGN.md); "nan" when the frame
// is not solved. status: "solved" or "no_solution". mode: lost_in_space, tracking or none.
// sigma_*: 1-σ from the covariance (cross-boresight: RMS boresight angle; roll: about +z):
// a-priori (from the centroid σ) and a-posteriori (`_post`: scaled by √reduced_chi2 of the
// fit's residuals).
// dropped_*: identified stars left out of the final fit (star_identifier.h step 7): with an
// unresolved catalog neighbour, with an excluded flag (blended), rejected as outliers.
// camera_refined: the camera parameters fitted to the frame's stars ("none", "focal",
// "focal+center+k1", …; `--refine`), and the camera of the answer: focal_px, principal point
// cx_px, cy_px (pixels, DESIGN.md convention), radial distortion k1, k2, k3 (of the
// normalised radius) and tangential p1, p2 (geometry/camera.h) — the start camera's values
// where not fitted. (k3, p1, p2 were added after k2; readers find columns by name.)
// false_match_bound: the bound on the probability that the answer is a false match
// (star_identifier.h). mirrored: 1 when the frame was solved with its points mirrored
// left-right (star_identifier.h "Parity": q and the camera are then the un-mirrored image's),
// else 0. reason: why not solved (commas replaced by ';').
// (mirrored was added before reason, which stays last.)
#include <filesystem>
#include <vector>

#include "startrail/attitude/star_identifier.h"
#include "startrail/geometry/camera.h"

namespace startrail {

CameraModel load_camera_json(const std::filesystem::path& path);
void save_camera_json(const std::filesystem::path& path, const CameraModel& camera);

inline constexpr const char* kAttitudeCsvColumns =
    "frame,time_s,q0,q1,q2,q3,matched,status,residual_arcsec,mode,sigma_cross_arcsec,"
    "sigma_roll_arcsec,focal_px,false_match_bound,points,time_ms,sigma_cross_post_arcsec,"
    "sigma_roll_post_arcsec,reduced_chi2,dropped_unresolved,dropped_flagged,dropped_outliers,"
    "camera_refined,cx_px,cy_px,k1,k2,k3,p1,p2,mirrored,reason";

// Writes atomically.
void write_attitude_csv(const std::filesystem::path& path,
                        const std::vector<FrameSolution>& solutions);

// One row of an attitude file as read back (for evaluation).
struct AttitudeRecord {
  int frame = 0;
  double time_s = 0;
  bool solved = false;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  int matched = 0;
  double residual_arcsec = 0;
  double sigma_cross_arcsec = 0, sigma_roll_arcsec = 0;            // 0 when the file lacks them
  double sigma_cross_post_arcsec = 0, sigma_roll_post_arcsec = 0;  // a-posteriori, likewise
  std::string mode;
  // The frame's camera (0 / empty when the file lacks the columns; the camera columns are
  // those of the answer, so only read for solved frames).
  std::string camera_refined;
  double focal_px = 0, cx_px = 0, cy_px = 0, k1 = 0, k2 = 0, k3 = 0, p1 = 0, p2 = 0;
  bool mirrored = false;  // false when the file lacks the column
};
// Needs frame,q0,q1,q2,q3,status; Error naming file:line otherwise.
std::vector<AttitudeRecord> read_attitude_csv(const std::filesystem::path& path);

}  // namespace startrail
