#pragma once
// Centroid methods for one detected component. Chosen by the CentroidMethod enum through
// make_centroider(); the CLI maps a name to the enum once (parse_centroid_method).
//
//   kCog    centre of gravity of the background-subtracted component pixels (those above
//           the detection threshold). Fast; slightly biased toward the pixel grid for faint
//           stars (threshold truncation).
//   kIwcog  iteratively weighted centre of gravity: a Gaussian weight of width psf_sigma
//           (estimated per star when 0) centred on the current estimate, over a window
//           around the component, iterated to a fixed point (converges for a Gaussian PSF:
//           the fixed point of a Gaussian weight on a Gaussian star is its centre).
//   kGauss  2-D Gaussian fit (pixel-integrated, circular σ, flux, background) by
//           Levenberg–Marquardt, see gaussian_fit.h.
//   kStreak streak fit for smeared stars (Gaussian PSF integrated along a line segment),
//           see streak_fit.h.
// Fits that fail fall back to the centre of gravity and set kFlagFitFailed.
//
// Uncertainty (sigma_xy, pixels per axis): for the fits the covariance (JᵀWJ)⁻¹ scaled by
// max(1, χ²/dof); for IWCoG linear error propagation of the pixel noise (background σ, plus
// photon noise when gain > 0) through the fixed point. For the CoG (cog_sigma) three terms:
//   1. the pixel noise, propagated linearly: Σ (x_i − x̂)² σ_i² / S², with σ the background's
//      pixel scatter (BackgroundMap::pixel_noise: the standard deviation, rounding included,
//      not the MAD, which is quantised on integer frames: −15 % … +50 % at σ = 1–3 ADU);
//   2. the background level's error, common to the aperture: σ_b² (Σ (x_i − x̂))² / S²;
//   3. the truncation of the star's wings by the aperture (see cog_sigma).
// Measured against the simulator's truth (bench/centroid_sigma_experiment, the paper preset
// with one change each, 3 seeds × 20 frames): RMS of error/σ per axis 1.00 (paper), 1.00–1.06
// (PSF σ 0.5–1.5 px), 1.19 (PSF 2.5 px), 1.03 / 1.05 (streaks of 2.5 / 10 px), 1.14 (5.6× the
// paper's noise), 1.15 (physical noise, gain given); with the MAD instead, before: 1.22
// (paper), 0.85–1.16 by PSF and smear. Still low: the faintest third at low SNR (1.20–1.24
// at 5.6× noise and physical noise; the same with the PSF σ given, so not the truncation
// term's PSF estimate; a term missing at low SNR, e.g. the noise moving the aperture's edge).
// sigma_calibration_test.cc asserts 0.8–1.25 on synthetic frames.
// accuracy_test.cc: IWCoG and Gaussian-fit values are calibrated (reported/actual ≈ 1.0),
// the CoG's 0.87–1.03 (it was 0.44–0.78 before the truncation term).
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "startrail/extract/detection.h"
#include "startrail/image/image.h"

namespace startrail {

enum class CentroidMethod { kCog, kIwcog, kGauss, kStreak };

// "cog", "iwcog", "gauss", "streak" → method; nullopt for anything else.
std::optional<CentroidMethod> parse_centroid_method(std::string_view name);
std::string_view centroid_method_name(CentroidMethod method);
// All method names, for help texts: "cog|iwcog|gauss|streak".
std::string centroid_method_names();

struct CentroidOptions {
  int window_margin = 3;    // pixels added on each side of the component's bounding box
                            // for the windowed methods (iwcog, gauss, streak)
  int max_window = 96;      // window edge limit, pixels (larger windows are cropped)
  double psf_sigma = 0;     // known PSF σ, pixels; 0 = estimate per star
  int max_iterations = 50;  // iterations of IWCoG / LM
  double tolerance = 1e-4;  // convergence of the position, pixels
  double gain = 0;          // e-/ADU for photon-noise weights; 0 = background noise only
};

// One component's centroid.
struct CentroidEstimate {
  double x = 0, y = 0;       // pixels
  double flux = 0;           // background-subtracted flux, ADU
  double sigma_xy = 0;       // 1-σ per axis, pixels (0 = unknown)
  double psf_sigma = 0;      // fitted or used PSF σ, pixels (0 = not estimated)
  double streak_length = 0;  // pixels (streak fit only)
  double streak_angle = 0;   // radians from +x toward +y, in (-π/2, π/2] (streak fit only)
  std::uint32_t flags = 0;   // kFlagStreak, kFlagFitFailed (core/star_point.h)
  int iterations = 0;
  bool converged = true;
};

// The window the windowed methods look at: the component's bounding box grown by margin,
// clipped to the image and to max_window.
struct PixelWindow {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // [x0, x1) × [y0, y1)
  int width() const { return x1 - x0; }
  int height() const { return y1 - y0; }
};
PixelWindow centroid_window(const Image& image, const Component& c, const CentroidOptions& o);

class Centroider {
 public:
  virtual ~Centroider() = default;
  virtual CentroidMethod method() const = 0;
  virtual CentroidEstimate estimate(const Image& image, const Component& component) const = 0;
};

std::unique_ptr<Centroider> make_centroider(CentroidMethod method,
                                            const CentroidOptions& options = {});

// The individual methods (make_centroider wraps these).
CentroidEstimate centre_of_gravity(const Image& image, const Component& c,
                                   const CentroidOptions& o = {});
CentroidEstimate weighted_centre_of_gravity(const Image& image, const Component& c,
                                            const CentroidOptions& o = {});
// The centre of gravity's 1-σ uncertainty per axis, pixels, at the estimate (x, y) with the
// background-subtracted flux `flux` of component c's pixels (see the header).
double cog_sigma(const Image& image, const Component& c, const CentroidOptions& o, double x,
                 double y, double flux);
// PSF σ guess from the window: σ² ≈ flux / (2π·peak) − 1/12 for a pixel-integrated
// Gaussian, clamped to [0.4, 10] pixels.
double estimate_psf_sigma(const Image& image, const Component& c, const CentroidOptions& o);

}  // namespace startrail
