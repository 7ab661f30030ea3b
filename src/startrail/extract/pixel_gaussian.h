#pragma once
// The pixel-integrated 1-D Gaussian shared by the PSF fits (gaussian_fit.cc, blend_split.cc,
// streak_fit.cc): one definition, so the single-star and the multi-star fits model a pixel
// identically.
#include <cmath>

namespace startrail::detail {

inline constexpr double kInvSqrt2 = 0.70710678118654752440;
inline constexpr double kInvSqrt2Pi = 0.39894228040143267794;

// The fraction of a unit 1-D Gaussian (standard deviation `sigma`, px) falling on the pixel
// [d - 0.5, d + 0.5] around the centre, with its derivatives with respect to the centre
// and to σ.
struct PixelGaussianFactor {
  double e, d_c, d_s;
};

inline PixelGaussianFactor pixel_gaussian_factor(double d, double sigma) {
  const double tp = d + 0.5, tm = d - 0.5;
  const double k = kInvSqrt2 / sigma;
  const double gp = kInvSqrt2Pi / sigma * std::exp(-0.5 * tp * tp / (sigma * sigma));
  const double gm = kInvSqrt2Pi / sigma * std::exp(-0.5 * tm * tm / (sigma * sigma));
  return {0.5 * (std::erf(tp * k) - std::erf(tm * k)), -(gp - gm), -(tp * gp - tm * gm) / sigma};
}

}  // namespace startrail::detail
