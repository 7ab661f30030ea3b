#pragma once
// PNG files in memory, for embedding pictures in a report as data URIs (svg_plot.h image()).
#include <string>

#include "startrail/image/render_png.h"

namespace startrail::report {

// The PNG file bytes of an 8-bit RGB picture; written as 8-bit grey when R = G = B
// everywhere (a third of the size). Deterministic (no time chunk). Throws Error for an
// empty or inconsistent picture.
std::string encode_png(const RgbImage& image);

// Smaller by an integer factor, each output pixel the mean of its factor × factor block: the
// sky noise averages down (by the factor) while a star, a few pixels wide, keeps most of its
// peak. (Keeping the brightest pixel of each block instead lifts the noise.)
RgbImage shrink_average(const RgbImage& image, int factor);

}  // namespace startrail::report
