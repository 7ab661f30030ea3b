#include "startrail/attitude/match_screening.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "startrail/geometry/rotation.h"

namespace startrail {

bool has_catalog_neighbour(const StarCatalog& catalog, std::uint32_t star, double radius_rad,
                           std::vector<std::size_t>& scratch) {
  if (!(radius_rad > 0) || star >= catalog.size()) return false;
  catalog.cone_search(catalog[star].unit, radius_rad, std::numeric_limits<double>::infinity(),
                      scratch);
  for (std::size_t i : scratch)
    if (i != star) return true;
  return false;
}

CatalogNeighbours::CatalogNeighbours(const StarCatalog& catalog, double max_radius_rad)
    : catalog_(&catalog),
      max_radius_rad_(max_radius_rad),
      separation_(std::make_unique<std::atomic<double>[]>(catalog.size())) {
  for (std::size_t i = 0; i < catalog.size(); ++i)
    separation_[i].store(std::numeric_limits<double>::quiet_NaN(), std::memory_order_relaxed);
}

bool CatalogNeighbours::within(std::uint32_t star, double radius_rad,
                               std::vector<std::size_t>& scratch) const {
  if (!(radius_rad > 0) || star >= catalog_->size()) return false;
  if (radius_rad > max_radius_rad_)
    return has_catalog_neighbour(*catalog_, star, radius_rad, scratch);
  double sep = separation_[star].load(std::memory_order_relaxed);
  if (std::isnan(sep)) {
    sep = std::numeric_limits<double>::infinity();
    const Eigen::Vector3d& u = (*catalog_)[star].unit;
    catalog_->cone_search(u, max_radius_rad_, std::numeric_limits<double>::infinity(), scratch);
    for (std::size_t i : scratch)
      if (i != star) sep = std::min(sep, angle_between(u, (*catalog_)[i].unit));
    separation_[star].store(sep, std::memory_order_relaxed);
  }
  return sep <= radius_rad;
}

OutlierRejection reject_outliers(const std::vector<DirectionPair>& pairs,
                                 const OutlierRejectionOptions& options) {
  OutlierRejection out;
  out.rejected.assign(pairs.size(), 0);
  out.estimate = quest(pairs);
  if (!(options.k_sigma > 0)) return out;
  // Median of a Rayleigh(1) variable: the residual angle over σ of a right σ.
  const double rayleigh_median = std::sqrt(2 * std::log(2.0));
  std::vector<DirectionPair> kept;
  std::vector<std::size_t> index;  // kept → input pair
  std::vector<double> z, sorted;
  std::size_t n = pairs.size();
  bool stale = false;  // the estimate predates the last rejection
  auto refit = [&] {
    kept.clear();
    index.clear();
    for (std::size_t i = 0; i < pairs.size(); ++i)
      if (!out.rejected[i]) kept.push_back(pairs[i]), index.push_back(i);
    if (stale) out.estimate = quest(kept);
    stale = false;
  };
  while (n > options.min_keep && out.estimate.valid) {
    refit();
    if (!out.estimate.valid) break;
    // Residual angle as the chord |b − A r| (= 2 sin(θ/2): θ to 1e-8 relative at 1′).
    z.resize(kept.size());
    const Eigen::Matrix3d A = out.estimate.q.toRotationMatrix();
    for (std::size_t i = 0; i < kept.size(); ++i)
      z[i] = (kept[i].sensor - A * kept[i].inertial).norm() / kept[i].sigma_rad;
    double scale = 1;
    if (options.robust_scale && kept.size() >= 4) {
      sorted = z;
      const std::size_t m = sorted.size() / 2;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(m),
                       sorted.end());
      double median = sorted[m];
      if (sorted.size() % 2 == 0)
        median =
            0.5 * (median + *std::max_element(sorted.begin(),
                                              sorted.begin() + static_cast<std::ptrdiff_t>(m)));
      // The fit absorbs 3 of the 2n residual components.
      const double dof = 2.0 * static_cast<double>(kept.size());
      scale = std::max(1.0, median / rayleigh_median * std::sqrt(dof / (dof - 3)));
    }
    out.scale = scale;
    const auto worst = std::max_element(z.begin(), z.end());
    if (*worst <= options.k_sigma * scale) break;
    out.rejected[index[static_cast<std::size_t>(worst - z.begin())]] = 1;
    ++out.count;
    --n;
    stale = true;
  }
  if (stale) refit();  // the loop stopped at min_keep right after a rejection
  return out;
}

}  // namespace startrail
