#pragma once
// Corrected star points (correct/corrected_point.h) against the simulator's truth: the error
// of each point before (x, y) and after (x_corr, y_corr) correction, summarised per status.
//
// Error of a point: e = position − truth, pixels, with the truth at the frame time (x_mid,
// y_mid: where the star is at mid-exposure, what an attitude solution needs) by default, or
// the exposure average (x_avg, y_avg: what an ideal centroid measures). Split into the
// component along the star's motion (the tangent of the true path, from the star's truth in
// the neighbouring frames) and across it: a curve fit can only remove the across-track part.
//
// Statistics of the error distances d_i = |e_i| (ErrorSummary):
//   rms  = sqrt(mean d²)       mean = mean d       mse = mean d² (px²)
//   paper_metric = sample variance of d (n − 1): what the paper's Table 2 calls "the mean
//   square error of the errors" (0.4709 → 0.0479, its "89.8 %"; ../shared/docs/METHOD.md).
// A point is matched to the truth star of its frame nearest to its measured position within
// the match radius (evaluate/point_matching.h, one-to-one per frame); unmatched points (false
// detections, blends) are counted and left out of the statistics.
#include <cstddef>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "startrail/correct/corrected_point.h"
#include "startrail/evaluate/truth.h"

namespace startrail {

struct ErrorSummary {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::size_t n = 0;
  double rms_px = kNaN;
  double rms_along_px = kNaN;      // RMS of the along-track component
  double rms_across_px = kNaN;     // RMS of the across-track component
  double mean_px = kNaN;           // mean distance
  double mse_px2 = kNaN;           // mean squared distance
  double paper_metric_px2 = kNaN;  // sample variance (n − 1) of the distances; NaN for n < 2
  double mean_dx_px = kNaN, mean_dy_px = kNaN;  // bias
  nlohmann::json to_json() const;
};

// One error vector with the unit direction of the star's motion at that point.
struct ErrorVector {
  double dx = 0, dy = 0;  // error, px
  double ux = 1, uy = 0;  // unit along-track direction
};
// Statistics of error vectors. Throws Error for a non-finite error or a direction whose
// length is not 1 (within 1e-6).
ErrorSummary summarize_errors(const std::vector<ErrorVector>& errors);

// Distances only (no components): the paper's Table 2 from its per-star distances.
ErrorSummary summarize_distances(const std::vector<double>& distances_px);

struct CorrectionEvaluationOptions {
  double match_radius_px = 3.0;            // measured point ↔ truth star, same frame
  bool truth_at_exposure_average = false;  // false: x_mid/y_mid (default); true: x_avg/y_avg
};

// One evaluated point (matched ones only).
struct EvaluatedPoint {
  std::size_t index = 0;  // into the corrected points given
  std::size_t truth = 0;  // into the truth given
  double x_true = 0, y_true = 0;
  ErrorVector before, after;
};

struct CorrectionGroup {
  std::string name;        // "all" or a status name ("corrected", "no_candidate", ...)
  std::size_t points = 0;  // points of this group (matched or not)
  ErrorSummary before, after;
};

struct CorrectionEvaluation {
  std::size_t points = 0, matched = 0, unmatched = 0;
  // "all" first, then every status present, in the order of CorrectionStatus.
  std::vector<CorrectionGroup> groups;
  std::vector<EvaluatedPoint> evaluated;
  // The group of a name, or nullptr.
  const CorrectionGroup* group(const std::string& name) const;
  // Fraction of all points with status corrected.
  double fraction_corrected() const;
  std::string to_text() const;  // before/after table per group
  nlohmann::json to_json() const;
};

CorrectionEvaluation evaluate_correction(const std::vector<CorrectedPoint>& points,
                                         const std::vector<TruthStar>& truth,
                                         const CorrectionEvaluationOptions& options = {});

}  // namespace startrail
