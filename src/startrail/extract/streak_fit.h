#pragma once
// Streak fit for smeared stars: a Gaussian PSF (σ) moved uniformly along a line segment of
// length L at angle θ (from +x toward +y) about the centre (cx, cy), sampled at the pixel
// centres. In the streak frame u = (x−cx)cosθ + (y−cy)sinθ, v = −(x−cx)sinθ + (y−cy)cosθ:
//   μ = b + F/(2L) · g(v) · [erf((u + L/2)/(√2σ)) − erf((u − L/2)/(√2σ))],
//   g(v) = exp(−v²/2σ²)/(√(2π)σ)     (→ a round Gaussian as L → 0).
// Parameters (cx, cy, L, θ, σ, F, b), Levenberg–Marquardt (numerical Jacobian for the shape
// parameters), started from the image moments of the component: θ from the principal axis,
// L = √(12(λ₁ − λ₂)) (a uniform segment has variance L²/12), σ² = λ₂.
// The centre is the mid-exposure position for a uniform motion.
#include "startrail/extract/centroid.h"

namespace startrail {

CentroidEstimate fit_streak(const Image& image, const Component& c, const CentroidOptions& o = {});

// The streak model above at one point (exposed for tests and the Cramér–Rao bound).
double streak_model(double x, double y, double cx, double cy, double length, double angle,
                    double sigma, double flux, double background);

}  // namespace startrail
