#pragma once
// Simulated star points without rendering (`startrail simulate --points-only`), for fast
// studies of trajectory models.
//
//  true points   x, y = (x_mid, y_mid): the star's position at the frame time
//                (mid-exposure), what an ideal instantaneous sensor would measure.
//  noisy points  x, y = (x_avg, y_avg) + Gaussian centroid noise: the exposure-averaged
//                position a centroider sees (it carries the dynamic imaging error: smear
//                along a curved path, rolling-shutter delay) plus random error.
// Centroid noise per axis, along and across the smear direction, from the Cramér–Rao
// bound of a 2-D Gaussian spot with N signal electrons on a background of variance B
// (electrons² per pixel; Mortensen et al., Nat. Methods 7, 2010, Eq. 6 without EM factor):
//   σ_a² = s_a² / N · [photon term, physical mode only] + 8π s_a³ s_b B / N²,
//   s_along² = σ_psf² + 1/12 + L²/12,  s_across² = σ_psf² + 1/12  (L = smear length, px;
//   1/12 is the pixelation variance, L²/12 the variance of a uniform smear).
// B = sky + dark + read² (physical), (σ_noise·gain)² (snr mode), 0 (none: no noise at all).
// A fixed σ per axis can be given instead (PointsOptions::centroid_sigma_px > 0).
// A noisy point is kept only when peak / √B ≥ PointsOptions::min_peak_snr (detectable);
// all stars are kept as true points. Noise is seeded by (seed, frame) and star order.
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/simulate/frame_renderer.h"

namespace startrail {

struct CentroidSigma {
  double along = 0, across = 0;  // px
  double rms() const;            // √((along² + across²)/2), the StarPoint::sigma_xy
};

// The CRB-like σ above; `photon_noise` adds the s²/N term.
CentroidSigma centroid_sigma_crb(double signal_e, double psf_sigma_px, double smear_px,
                                 double background_var_e2, bool photon_noise);

struct FramePoints {
  std::vector<StarPoint> truth;  // all listed stars
  std::vector<StarPoint> noisy;  // detectable ones, with centroid noise
};

// Points of one frame from its truth.
FramePoints simulate_points(const FrameRenderer& renderer, const FrameTruth& frame,
                            const std::vector<StarTruth>& stars);

}  // namespace startrail
