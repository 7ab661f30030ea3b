#pragma once
// Star photometry: V magnitude → expected photo-electrons.
//
//   electrons/s = photon_flux_v0 · 10^(−0.4·V) · A · QE · transmission,  A = π (D/2)²
//
// photon_flux_v0 is the photon flux of a V = 0 star above the atmosphere in the sensor's
// pass band. Default 1.0e10 photons s⁻¹ m⁻²: a V = 0 star gives ≈ 1000 photons s⁻¹ cm⁻² Å⁻¹
// at 550 nm (Bessell 1998 zero point, 3.63e−9 erg s⁻¹ cm⁻² Å⁻¹), i.e. ≈ 8.8e9 m⁻² s⁻¹ over the
// 88 nm Johnson V band; a silicon star sensor's broader band adds somewhat more, so 1e10 is a
// round, slightly conservative figure. The star's colour (B−V) is ignored.
namespace startrail {

struct PhotometryOptions {
  double photon_flux_v0 = 1.0e10;    // photons s⁻¹ m⁻² for V = 0 (see above)
  double aperture_diameter_mm = 30;  // entrance pupil diameter, mm (f/1.44 at f = 43.3 mm)
  double quantum_efficiency = 0.6;   // electrons per photon, (0, 1]
  double optics_transmission = 0.8;  // lens transmission, (0, 1]

  // Throws Error on non-positive or non-finite values (QE and transmission must be ≤ 1).
  void validate() const;
  // Collecting area, m².
  double aperture_area_m2() const;
  // Expected photo-electrons per second of a star of magnitude vmag.
  double electrons_per_second(double vmag) const;
};

}  // namespace startrail
