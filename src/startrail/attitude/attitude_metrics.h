#pragma once
// Attitude accuracy against the simulator's truth (truth_frames.csv: frame, q0..q3).
//  - the paper's metric (its Table 7): mean absolute error of each quaternion component,
//    |q̂_i − q_i| with q̂ sign-aligned to q (q and −q are the same attitude);
//  - the error angle (geometry/rotation.h attitude_error) split into cross-boresight (angle
//    between the boresights) and roll (twist about the boresight), arcsec: mean, RMS, p95;
//  - the fraction of truth frames solved, and the RMS predicted σ next to the measured RMS.
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/attitude/attitude_file.h"

namespace startrail {

struct TruthAttitude {
  int frame = 0;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};
// Columns frame,q0,q1,q2,q3 needed; Error naming file:line otherwise.
std::vector<TruthAttitude> read_truth_attitudes(const std::filesystem::path& path);

struct ErrorStats {
  double mean = 0, rms = 0, p95 = 0, max = 0;  // arcsec (of |value| for roll)
};

struct AttitudeEvaluation {
  int truth_frames = 0;
  int solved = 0;
  int solved_not_in_truth = 0;
  double fraction_solved = 0;
  double mean_abs_q[4] = {0, 0, 0, 0};  // Table 7 metric per component q0..q3
  ErrorStats total, cross, roll;
  double predicted_cross_rms = 0, predicted_roll_rms = 0;  // from the files' σ columns
  // From the a-posteriori σ columns (0 when the file has none).
  double posterior_cross_rms = 0, posterior_roll_rms = 0;
  int worse_than_1_deg = 0;  // solved frames more than 1° off (wrong answers)
  std::string to_text() const;
  std::string to_json() const;  // one line
};

AttitudeEvaluation evaluate_attitude(const std::vector<AttitudeRecord>& estimates,
                                     const std::vector<TruthAttitude>& truth);

}  // namespace startrail
