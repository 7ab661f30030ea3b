#include "startrail/simulate/photometry.h"

#include <fmt/format.h>

#include <cmath>

#include "startrail/core/error.h"

namespace startrail {

void PhotometryOptions::validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(photon_flux_v0))
    throw Error(fmt::format("photometry.photon_flux_v0: expected a positive number, got {}",
                            photon_flux_v0));
  if (!positive(aperture_diameter_mm))
    throw Error(fmt::format("photometry.aperture_diameter_mm: expected > 0 mm, got {}",
                            aperture_diameter_mm));
  if (!positive(quantum_efficiency) || quantum_efficiency > 1)
    throw Error(fmt::format("photometry.quantum_efficiency: expected in (0, 1], got {}",
                            quantum_efficiency));
  if (!positive(optics_transmission) || optics_transmission > 1)
    throw Error(fmt::format("photometry.optics_transmission: expected in (0, 1], got {}",
                            optics_transmission));
}

double PhotometryOptions::aperture_area_m2() const {
  const double r_m = 0.5 * aperture_diameter_mm * 1e-3;
  return M_PI * r_m * r_m;
}

double PhotometryOptions::electrons_per_second(double vmag) const {
  return photon_flux_v0 * std::pow(10.0, -0.4 * vmag) * aperture_area_m2() * quantum_efficiency *
         optics_transmission;
}

}  // namespace startrail
