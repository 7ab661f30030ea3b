#pragma once
// A corrected star point: one point of a trajectory with the position a correction model
// (the ellipsoid model of the paper, or the kinematic model) gives for it. This is the value
// type every correction method produces and that `evaluate corrected` and `attitude
// --use-corrected` read.
//
// File format (CSV, one header row, one point per row, rows grouped by trajectory):
//   trajectory,frame,time_s,x,y,flux,peak,pixels,sigma_xy,flags,streak_length,
//   streak_angle_deg,hip,x_corr,y_corr,sigma_corr,status
// The columns up to `hip` are those of a trajectory file (track/trajectory.h), unchanged.
// x_corr, y_corr: the corrected position, pixels (x right, y down, (0, 0) the centre of the
// top-left pixel); equal to x, y when the point was not corrected. sigma_corr: 1-σ
// uncertainty of the corrected position per axis, pixels (0 = unknown). status: one of the
// names of CorrectionStatus below.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "startrail/core/star_point.h"

namespace startrail {

enum class CorrectionStatus {
  kCorrected,    // "corrected": x_corr, y_corr from the model
  kNoCandidate,  // "no_candidate": the model gave no acceptable position; x_corr = x
  kNotFitted,    // "not_fitted": the point is not on a trajectory the model covers
  kModelMisfit,  // "model_misfit": the model does not fit here (residuals far above σ)
};

// The file name of a status ("corrected", "no_candidate", "not_fitted", "model_misfit").
std::string_view to_string(CorrectionStatus status);
// The status of a name; nullopt for an unknown name.
std::optional<CorrectionStatus> parse_correction_status(std::string_view name);

struct CorrectedPoint {
  int trajectory = 0;  // id of the trajectory the point belongs to (>= 1)
  StarPoint point;     // the point as measured
  double x_corr = 0, y_corr = 0;
  double sigma_corr = 0;
  CorrectionStatus status = CorrectionStatus::kNotFitted;
};

// Reads a corrected-point file. Throws Error naming file and line for a missing column, a
// malformed or non-finite number, or an unknown status.
std::vector<CorrectedPoint> read_corrected_points(const std::filesystem::path& path);
// Writes atomically (the file appears whole or not at all), in the given order.
void write_corrected_points(const std::filesystem::path& path,
                            const std::vector<CorrectedPoint>& points);

}  // namespace startrail
