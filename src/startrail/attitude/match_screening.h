#pragma once
// Screening of identified stars before the final attitude fit: the matched points whose
// position is not their star's. Shared by the identifier (star_identifier.h, step 7) and the
// experiments' re-estimation (experiment/attitude_comparison.h), so both drop the same kinds
// of stars by the same rules.
//
//  - An unresolved catalog neighbour: two stars closer than the extractor resolves are one
//    point at their photocentre, d·r/(1 + r) from the brighter one (d their separation, r the
//    flux ratio), whatever σ the extractor gives it. The case that showed it: HIP 115125/115126
//    (0.2 px apart in the paper preset) came out 0.11 px from either star with σ 0.006 px,
//    18 σ off, in a third of the frames — it doubled the RMS attitude error and made the
//    a-priori covariance 2× too optimistic. The neighbours searched are the given catalog's
//    (for the identifier: the database's, V < its limit), with no magnitude cut: at a V < 6.5
//    limit the faintest neighbour of a V 1.5 star is 5 mag fainter (r = 1 %), which still
//    moves it 0.04 px at 4 px, several times the σ of such a bright star. Neighbours fainter
//    than the catalog are not known here; the outlier rejection below catches those that
//    matter (shift ≫ σ).
//  - Outliers: the matched stars whose residual from the fit exceeds k σ (each star's own σ),
//    removed one at a time, the worst first, refitting after each, never below a minimum
//    count. With `robust_scale`, σ is first multiplied by max(1, s), s the frame's robust σ
//    scale (median residual / σ over the Rayleigh median √(2 ln 2), corrected for the
//    3 fitted parameters): when every σ of a frame is understated by a common factor (real
//    images: 0.2 px residuals at stated 0.05 px), k σ would otherwise reject good stars by
//    the dozen; s only ever loosens the threshold, never tightens it.
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "startrail/attitude/estimation.h"
#include "startrail/catalog/star_catalog.h"

namespace startrail {

// True when a star of `catalog` other than `star` lies within radius_rad (inclusive) of
// catalog[star]. `scratch` is reused between calls (no allocation in a loop).
bool has_catalog_neighbour(const StarCatalog& catalog, std::uint32_t star, double radius_rad,
                           std::vector<std::size_t>& scratch);

// The same question for many stars of one catalog, each star's nearest-neighbour separation
// computed on its first use (one cone search of max_radius_rad) and kept: an identifier asks
// it of every matched star in every pass of every frame. Thread-safe (concurrent first uses
// of a star compute and store the same value). The catalog must outlive it.
class CatalogNeighbours {
 public:
  CatalogNeighbours(const StarCatalog& catalog, double max_radius_rad);
  // has_catalog_neighbour(catalog, star, radius_rad); a radius above max_radius_rad is searched
  // afresh.
  bool within(std::uint32_t star, double radius_rad, std::vector<std::size_t>& scratch) const;

 private:
  const StarCatalog* catalog_;
  double max_radius_rad_;
  // Per star: NaN = not yet known, +inf = none within max_radius_rad_, else the separation.
  std::unique_ptr<std::atomic<double>[]> separation_;
};

struct OutlierRejectionOptions {
  // Residual threshold in σ (the residual angle over the pair's sigma_rad; for a right σ the
  // angle is Rayleigh-distributed, P(> 5 σ) = e^(−12.5) = 3.7e-6 a star). 0 = no rejection.
  double k_sigma = 5.0;
  // Never reject below this many pairs (the identifier: its min_matches).
  std::size_t min_keep = 5;
  // Scale σ by max(1, the frame's robust σ scale) before the test (see the header).
  bool robust_scale = true;
};

struct OutlierRejection {
  AttitudeEstimate estimate;   // QUEST of the kept pairs (of all when none was rejected)
  std::vector<char> rejected;  // per input pair: 1 = rejected
  int count = 0;               // pairs rejected
  double scale = 1;            // σ factor of the last test (1 unless robust_scale raised it)
};

// QUEST of `pairs`, then the rejection loop of the header. The kept pairs keep their order
// (the estimate is bit-identical to quest() of them). An invalid first fit rejects nothing.
OutlierRejection reject_outliers(const std::vector<DirectionPair>& pairs,
                                 const OutlierRejectionOptions& options = {});

}  // namespace startrail
