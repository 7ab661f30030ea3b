#include "startrail/evaluate/error_statistics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "startrail/core/error.h"

namespace startrail {

ErrorStatistics error_statistics(std::span<const double> values) {
  if (values.empty()) throw Error("error statistics: no values");
  ErrorStatistics s;
  s.count = values.size();
  const double n = static_cast<double>(values.size());
  double sum = 0, sum2 = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double v = values[i];
    if (!std::isfinite(v))
      throw Error(fmt::format("error statistics: value {} is not finite ({})", i, v));
    sum += v;
    sum2 += v * v;
    s.max = i == 0 ? v : std::max(s.max, v);
  }
  s.mean = sum / n;
  s.mse = sum2 / n;
  s.rms = std::sqrt(s.mse);
  double dev2 = 0;  // two-pass for accuracy
  for (double v : values) dev2 += (v - s.mean) * (v - s.mean);
  s.sample_variance = values.size() > 1 ? dev2 / (n - 1) : 0;
  s.sample_std = std::sqrt(s.sample_variance);
  s.population_std = std::sqrt(dev2 / n);
  std::vector<double> sorted(values.begin(), values.end());
  std::sort(sorted.begin(), sorted.end());
  const std::size_t m = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[m] : 0.5 * (sorted[m - 1] + sorted[m]);
  return s;
}

std::vector<double> error_distances(std::span<const double> x, std::span<const double> y,
                                    std::span<const double> x_true,
                                    std::span<const double> y_true) {
  if (y.size() != x.size() || x_true.size() != x.size() || y_true.size() != x.size())
    throw Error(fmt::format("error distances: unequal lengths {}, {}, {}, {}", x.size(), y.size(),
                            x_true.size(), y_true.size()));
  std::vector<double> d(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) d[i] = std::hypot(x[i] - x_true[i], y[i] - y_true[i]);
  return d;
}

double relative_reduction(double before, double after) {
  if (!(before != 0) || !std::isfinite(before) || !std::isfinite(after))
    throw Error(fmt::format("relative reduction: needs a finite non-zero 'before', got {} -> {}",
                            before, after));
  return (before - after) / before;
}

QuaternionComponentErrors quaternion_component_errors(
    std::span<const QuaternionComponents> estimated,
    std::span<const QuaternionComponents> reference) {
  if (estimated.empty() || estimated.size() != reference.size())
    throw Error(fmt::format("quaternion errors: need equal non-zero counts, got {} and {}",
                            estimated.size(), reference.size()));
  QuaternionComponentErrors e;
  for (std::size_t k = 0; k < estimated.size(); ++k)
    for (std::size_t i = 0; i < 4; ++i)
      e.mean_abs[i] += std::abs(estimated[k][i] - reference[k][i]);
  for (double& v : e.mean_abs) v /= static_cast<double>(estimated.size());
  e.mean_all = 0.25 * (e.mean_abs[0] + e.mean_abs[1] + e.mean_abs[2] + e.mean_abs[3]);
  return e;
}

double quaternion_angle_deg(const QuaternionComponents& a, const QuaternionComponents& b) {
  double dot = 0, na = 0, nb = 0;
  for (std::size_t i = 0; i < 4; ++i) {
    dot += a[i] * b[i];
    na += a[i] * a[i];
    nb += b[i] * b[i];
  }
  if (!(na > 0) || !(nb > 0)) throw Error("quaternion angle: zero quaternion");
  const double c = std::min(1.0, std::abs(dot) / std::sqrt(na * nb));
  return 2 * std::acos(c) * 180 / std::numbers::pi;
}

}  // namespace startrail
