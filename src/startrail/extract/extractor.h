#pragma once
// Star point extraction from one frame: background → threshold + components → centroids;
// in a frame whose bright stars are streaks (a slew), the fragments of one streak are merged
// and pieces re-centred along the frame's streaks (streak_fragments.h; a static frame stops
// at its gate, 1.4 µs, output bit for bit as without it: BM_ExtractCog 0.991 vs 0.986 ms CPU
// with ExtractOptions::streaks off, medians of 30 interleaved runs; 0.998–1.045 over 5 runs).
//   ExtractResult r = extract_star_points(image);  // defaults: matched filter, k = 5σ_f, CoG
// Points carry frame 0 and the image's info.time_s (0 when absent); a caller processing a
// sequence sets frame and time_s. Nothing is printed: empty or saturated frames show up in
// the diagnostics (the CLI warns).
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/extract/background.h"
#include "startrail/extract/blend_split.h"
#include "startrail/extract/centroid.h"
#include "startrail/extract/detection.h"
#include "startrail/extract/streak_fragments.h"
#include "startrail/image/image.h"

namespace startrail {

struct ExtractOptions {
  BackgroundOptions background;  // tiles 64 px, every 5th pixel sampled, 3σ clipping
  DetectionOptions detection;    // matched filter (PSF σ 1 px), k = 5σ_f, ≥ 3 pixels,
                                 // hot-pixel and blend tests
  CentroidMethod method = CentroidMethod::kCog;
  CentroidOptions centroid;       // windows, PSF σ, iterations, gain
  BlendSplitOptions split;        // close pairs split into two stars (blend_split.h); off by
                                  // default, never with CentroidMethod::kStreak, nor in a
                                  // streaked frame (a streak is not a pair)
  StreakFragmentOptions streaks;  // streaked frames: fragments merged, points re-centred
                                  // along the streak (streak_fragments.h); on by default,
                                  // static frames untouched
  // Saturation level, ADU; NaN = use image.info.saturation.
  double saturation = NAN;
  // Points whose local background σ (the tile map's, at the peak) exceeds this many times
  // the median over the frame's tiles are flagged kFlagRoughBackground: lit buildings and
  // trees, glare, clouds — texture the background map cannot follow, whose components are
  // rarely stars. On sky the tiles' σ stays within 0.55–1.4× the median (data/real, with a
  // strong gradient and vignetting added), on a lit textured foreground 13–90×. 0 = off.
  double rough_background_factor = 3.0;
};

struct ExtractDiagnostics {
  double background = 0;          // global clipped median, ADU
  double noise = 0;               // global background σ, ADU
  double filtered_noise = 0;      // global σ_f of the matched-filtered image, ADU (kPsf)
  int components_found = 0;       // above the threshold, before rejection
  int rejected_small = 0;         // fewer than min_pixels
  int rejected_large = 0;         // more than max_pixels
  int rejected_hot = 0;           // hot pixel / single event test
  int blended = 0;                // accepted but flagged blended
  int split_candidates = 0;       // components the blend splitting fitted
  int split = 0;                  // components split into two star points (kFlagSplit)
  int fit_failed = 0;             // fit fell back to the centre of gravity
  bool streaked = false;          // the frame's stars are streaks (streak_fragments.h)
  double streak_length = 0;       // their median length, px (0: not measured)
  double streak_mask_length = 0;  // the gate's median mask length, px (0: not measured)
  int streak_merged = 0;          // components merged into another (fragments of a streak)
  int streak_centred = 0;         // points re-centred along the streak (kFlagStreak)
  int streak_unblended = 0;       // blend flags cleared: the maxima lie on one streak
  long long invalid_pixels = 0;   // non-finite pixels among the background samples
  double saturated_fraction = 0;  // fraction of the background samples at saturation
  bool empty_image = false;       // no pixels at all
  double elapsed_ms = 0;          // wall time of this call
  // Measured / derived σ_f of the filtered background when > 1.15 (correlated pixel noise:
  // JPEG, demosaiced or resampled frames; detection.h), else 1.
  double correlated_noise_ratio = 1;
  // Points flagged kFlagRoughBackground.
  int rough_background = 0;
};

struct ExtractResult {
  std::vector<StarPoint> points;  // in raster order of the components' first pixels
  ExtractDiagnostics diagnostics;
};

ExtractResult extract_star_points(const Image& image, const ExtractOptions& options = {});

}  // namespace startrail
