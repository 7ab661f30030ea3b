#pragma once
// Summary statistics of position errors, with the paper's metrics beside the plain ones
// (../shared/docs/METHOD.md, "What the paper reports"):
// - Table 2's "mean square error of the errors" (0.4709 -> 0.0479, the "89.8 %") is the
//   *sample variance* (n − 1) of the per-star error distances, not a mean squared error;
// - Table 5's "mean square error" per axis is a standard deviation of the differences
//   (n − 1 for the 0702 x column, n for the three others: the paper mixes both);
// - Table 7's "mean of quaternion errors" is the mean absolute difference per quaternion
//   component.
// Used by `evaluate corrected` and the experiments; the paper's own numbers are unit tests.
#include <array>
#include <cstddef>
#include <span>
#include <vector>

namespace startrail {

struct ErrorStatistics {
  std::size_t count = 0;
  double mean = 0;             // mean of the values (px for distances)
  double rms = 0;              // sqrt(mean of squares)
  double mse = 0;              // mean of squares (px²)
  double sample_variance = 0;  // Σ(v − mean)² / (n − 1): the paper's Table 2 metric (0 if n < 2)
  double sample_std = 0;       // sqrt(sample_variance)
  double population_std = 0;  // sqrt(Σ(v − mean)² / n)
  double median = 0;
  double max = 0;
};

// Statistics of `values` (e.g. error distances |corrected − true|). Throws Error for an
// empty span or a non-finite value.
ErrorStatistics error_statistics(std::span<const double> values);

// Per-point distances |(x, y) − (x_true, y_true)|, px. Throws Error for unequal lengths.
std::vector<double> error_distances(std::span<const double> x, std::span<const double> y,
                                    std::span<const double> x_true, std::span<const double> y_true);

// (before − after) / before: 0.898 for the paper's 0.4709 -> 0.0479. Throws Error when
// before is 0 or not finite.
double relative_reduction(double before, double after);

// Quaternions as (q0, q1, q2, q3), scalar first.
using QuaternionComponents = std::array<double, 4>;

struct QuaternionComponentErrors {
  std::array<double, 4> mean_abs{};  // mean |q_i − r_i| per component over the pairs
  double mean_all = 0;               // mean of the four: the paper's Table 7 "mean of all"
};

// The paper's Table 7 metric. No sign alignment (q and −q differ), as in the paper. Throws
// Error for unequal or zero lengths.
QuaternionComponentErrors quaternion_component_errors(
    std::span<const QuaternionComponents> estimated,
    std::span<const QuaternionComponents> reference);

// Rotation angle between two attitude quaternions, degrees: 2·acos(|a·b| / (|a| |b|)).
double quaternion_angle_deg(const QuaternionComponents& a, const QuaternionComponents& b);

}  // namespace startrail
