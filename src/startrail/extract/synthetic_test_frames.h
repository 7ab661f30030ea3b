#pragma once
// Synthetic frames for the extraction tests and benchmark (independent of the simulator):
// pixel-integrated Gaussian stars (erf per axis), streaks by sub-stepping a pixel-integrated
// Gaussian along a segment, and Gaussian (signal-dependent variance) or Poisson noise from
// a seeded generator. Units: electrons = ADU (gain 1).
#include <algorithm>
#include <cmath>
#include <random>

#include "startrail/image/image.h"

namespace startrail::synthetic {

inline double pixel_fraction(double d, double sigma) {
  const double k = 1.0 / (std::sqrt(2.0) * sigma);
  return 0.5 * (std::erf((d + 0.5) * k) - std::erf((d - 0.5) * k));
}

// Adds a pixel-integrated circular Gaussian of total flux `flux` at (cx, cy).
inline void add_star(Image& img, double cx, double cy, double sigma, double flux) {
  const int r = static_cast<int>(std::ceil(6 * sigma)) + 1;
  const int x0 = std::max(0, static_cast<int>(std::floor(cx)) - r);
  const int x1 = std::min(img.width - 1, static_cast<int>(std::floor(cx)) + r);
  const int y0 = std::max(0, static_cast<int>(std::floor(cy)) - r);
  const int y1 = std::min(img.height - 1, static_cast<int>(std::floor(cy)) + r);
  for (int y = y0; y <= y1; ++y) {
    const double fy = pixel_fraction(y - cy, sigma);
    for (int x = x0; x <= x1; ++x)
      img.at(x, y) += static_cast<float>(flux * fy * pixel_fraction(x - cx, sigma));
  }
}

// A star moving uniformly over a segment of `length` px at `angle` (rad, +x toward +y)
// centred on (cx, cy) during the exposure: `steps` sub-exposures of flux / steps each.
inline void add_streak(Image& img, double cx, double cy, double length, double angle, double sigma,
                       double flux, int steps = 0) {
  if (steps <= 0) steps = std::max(1, static_cast<int>(std::ceil(length * 8)) + 1);
  if (length <= 0 || steps == 1) {
    add_star(img, cx, cy, sigma, flux);
    return;
  }
  for (int i = 0; i < steps; ++i) {
    const double t = (i + 0.5) / steps - 0.5;
    add_star(img, cx + t * length * std::cos(angle), cy + t * length * std::sin(angle), sigma,
             flux / steps);
  }
}

// Replaces each pixel mean μ (plus `background`) by a noisy sample: Gaussian with variance
// read_noise² + background + μ (poisson = false), or Poisson(background + μ) + N(0, read²).
template <class Rng>
void add_noise(Image& img, Rng& rng, double background, double read_noise, bool poisson = false) {
  std::normal_distribution<double> normal(0.0, 1.0);
  for (float& v : img.data) {
    const double mean = background + std::max(0.0, static_cast<double>(v));
    double s;
    if (poisson) {
      std::poisson_distribution<long long> p(mean);
      s = static_cast<double>(p(rng)) + read_noise * normal(rng);
    } else {
      s = mean + std::sqrt(read_noise * read_noise + mean) * normal(rng);
    }
    v = static_cast<float>(s);
  }
}

}  // namespace startrail::synthetic
