#pragma once
// Detection: threshold at background + k·σ (local, from a BackgroundMap), then 8-connected
// components of the pixels above it (run-length encoding, one pass with union-find over
// the runs), then rejection of hot pixels / single-pixel events and a blend flag.
//
// Rejected: components with fewer than min_pixels pixels (single-pixel events, noise), or
// more than max_pixels (glare, the Moon); and "hot pixels": components whose brightest
// 8-neighbour of the peak is below min_neighbour_fraction of the peak (both above the local
// background) — a star's image, even one sharp as σ = 0.4 px, spreads > 10 % into its
// neighbours, a hot pixel or a cosmic-ray hit does not.
// Blended: another local maximum of the component, at least deblend_min_separation pixels
// from the brightest and at least k·σ above the background, from which the straight path to
// the brightest dips by more than max(deblend_contrast_sigma·σ, deblend_contrast_fraction·h)
// (h = the secondary's height above the background). Blends are flagged, not split.
#include <cstdint>
#include <vector>

#include "startrail/extract/background.h"
#include "startrail/image/image.h"

namespace startrail {

struct DetectionOptions {
  double sigma_k = 5.0;                    // threshold above the local background, in σ
  int min_pixels = 3;                      // fewer pixels: rejected (single-pixel events)
  int max_pixels = 200000;                 // more pixels: rejected (glare, extended objects)
  double min_neighbour_fraction = 0.05;    // hot-pixel test (see above); 0 disables it
  double deblend_min_separation = 2.0;     // pixels
  double deblend_contrast_sigma = 3.0;     // dip needed, in σ of the background noise
  double deblend_contrast_fraction = 0.2;  // dip needed, fraction of the secondary's height
};

// A horizontal run of pixels above the threshold: row y, columns [x0, x1).
struct PixelRun {
  int y = 0, x0 = 0, x1 = 0;
};

struct Component {
  std::vector<PixelRun> runs;                      // sorted by row, then column
  int x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // bounding box, inclusive
  int pixels = 0;
  int peak_x = 0, peak_y = 0;  // brightest pixel
  float peak_value = 0;        // its raw value, ADU
  double background = 0;       // local background level at the peak, ADU
  double noise = 0;            // local background σ at the peak, ADU
  bool touches_edge = false;   // bounding box on the image border
  bool saturated = false;      // some pixel >= image.info.saturation
  bool blended = false;        // see above
};

struct DetectionResult {
  std::vector<Component> components;  // accepted, in raster order of their first pixel
  int found = 0;                      // all components above the threshold
  int rejected_small = 0;
  int rejected_large = 0;
  int rejected_hot = 0;
};

// Throws Error for options out of range or a background map of another size.
DetectionResult detect_components(const Image& image, const BackgroundMap& background,
                                  const DetectionOptions& options = {});

}  // namespace startrail
