#pragma once
// The background-subtracted flux of a component's pixels and its first moments, the sums
// behind its centre of gravity: s = Σ v, sx = Σ v·x, sy = Σ v·y with v = pixel − the
// component's local background (ADU; x, y in pixels). Shared by the CoG centroid, the blend
// test's moments and the streak grouping, so the three agree to the last bit.
#include <cstddef>

#include "startrail/extract/detection.h"
#include "startrail/image/image.h"

namespace startrail {

struct ComponentSums {
  double s = 0, sx = 0, sy = 0;
};

inline ComponentSums component_sums(const Image& image, const Component& c) {
  ComponentSums m;
  for (const PixelRun& r : c.runs) {
    const float* row = image.data.data() + static_cast<std::size_t>(r.y) * image.width;
    for (int x = r.x0; x < r.x1; ++x) {
      const double v = row[x] - c.background;
      m.s += v;
      m.sx += v * x;
      m.sy += v * r.y;
    }
  }
  return m;
}

}  // namespace startrail
