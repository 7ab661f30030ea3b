#pragma once
// Cramér–Rao bound of centroid estimates for a pixel model.
//
// For independent pixels with means μ_i(θ) and variances v_i (Gaussian noise with a
// θ-independent variance, or Poisson noise where v_i = μ_i), the Fisher information is
//   F = Σ_i (∂μ_i/∂θ)(∂μ_i/∂θ)ᵀ / v_i,
// and any unbiased estimator has Cov(θ̂) ⪰ F⁻¹. (For Gaussian noise whose variance depends
// on θ the exact Fisher matrix has an extra ½ Σ (∂v/∂θ)²/v² term; it is small here and
// omitted, which makes the bound slightly conservative — i.e. lower — only by that term.)
// The derivatives are central differences of the caller's model, so the bound is that of
// exactly the pixels the caller renders (pixel integration, streaks, windows and all).
//
// Closed forms for reference (circular Gaussian PSF of width σ, unit pixels, flux N):
//   photon-limited:     σ_x² ≥ σ² / N
//   background-limited: σ_x² ≥ 8π σ⁴ σ_b² / N²   (σ_b: per-pixel background noise)
#include <Eigen/Dense>
#include <functional>

namespace startrail {

// Pixel means for parameters θ (any fixed order of pixels).
using PixelMeanModel = std::function<Eigen::VectorXd(const Eigen::VectorXd& params)>;

// F for the model at params; steps[i] is the difference step of parameter i.
Eigen::MatrixXd fisher_information(const PixelMeanModel& model, const Eigen::VectorXd& params,
                                   const Eigen::VectorXd& pixel_variance,
                                   const Eigen::VectorXd& steps);

// F⁻¹ (throws Error when F is singular, i.e. a parameter is not identifiable).
Eigen::MatrixXd cramer_rao_bound(const PixelMeanModel& model, const Eigen::VectorXd& params,
                                 const Eigen::VectorXd& pixel_variance,
                                 const Eigen::VectorXd& steps);

// Closed-form approximation above: sqrt(σ²/N + 8πσ⁴σ_b²/N²), pixels per axis.
double crb_gaussian_approx(double flux, double psf_sigma, double background_sigma);

}  // namespace startrail
