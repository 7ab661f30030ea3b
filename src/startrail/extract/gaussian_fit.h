#pragma once
// 2-D Gaussian fit of one component: a circular, pixel-integrated Gaussian
//   μ(x, y) = b + F · Ex(x) · Ey(y),  Ex(x) = ½[erf((x − cx + ½)/(√2σ)) − erf((x − cx − ½)/(√2σ))]
// with parameters (cx, cy, σ, F, b), fitted by Levenberg–Marquardt over the centroid window
// (saturated and non-finite pixels excluded), started from the weighted centre of gravity.
// Weights: background σ² (plus model signal / gain when gain > 0, in a second pass).
#include "startrail/extract/centroid.h"

namespace startrail {

CentroidEstimate fit_gaussian(const Image& image, const Component& c,
                              const CentroidOptions& o = {});

// Pixel-integrated 1-D Gaussian factor Ex above (fraction of a unit flux falling in the
// pixel centred at offset d = x − cx).
double pixel_gaussian_fraction(double d, double sigma);

}  // namespace startrail
