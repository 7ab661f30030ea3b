#pragma once
// The picture `startrail extract --overlay` writes of each frame: the frame in grey
// (render_grey_indexed: the sky level black, star cores white, asinh stretch) with a ring
// about every star point — green, yellow when saturated, magenta when blended — 2 px thick
// (visible when the picture is scaled down), its radius growing with the point's pixel
// count, and a cyan line along a streak's length and angle.
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/image/image.h"
#include "startrail/image/render_png.h"

namespace startrail {

IndexedImage render_extraction_overlay(const Image& image, const std::vector<StarPoint>& points);
// The same into `out`, reusing its storage (render_grey_indexed).
void render_extraction_overlay(const Image& image, const std::vector<StarPoint>& points,
                               IndexedImage& out);

}  // namespace startrail
