#pragma once
// Background level and noise of a frame, robust to stars.
//
// The frame is cut into square tiles. In each tile a subsample of the pixels (every
// `sample_step`-th pixel in x and y) is sigma-clipped about its median; the tile's level is
// the clipped median and its noise σ = 1.4826·MAD (median absolute deviation; the clipped
// standard deviation when the MAD is 0, e.g. for coarsely quantised data). For integer samples
// with σ < 1 ADU the level is their clipped mean instead: the median of integers is an
// integer, up to ½ ADU (> ½σ) off the mean pixel value, an error the matched filter passes
// whole (background.cc, quantized_level). A 3 × 3 median filter over the tile grid removes
// tiles dominated by a bright star. Values between tile centres are bilinear interpolations
// (constant beyond the outer tile centres).
// The global level and noise are the same clipped statistics of the frame's samples (an evenly
// strided subset of at most 8192 of them).
// Non-finite pixels (NaN, ±inf) are ignored.
//
// For the centroid uncertainty (centroid.h) two more grids, built the same way: pixel_noise,
// the standard deviation of the clipped samples corrected for the clipping (a Gaussian
// truncated at ±c·σ), and level_error, the 1-σ error of the level itself. Why not the MAD:
// on integer-valued frames it is quantised (1.4826 × a multiple of ½ ADU), so for a
// background σ of 1–3 ADU it is off by −15 % to +50 % (paper preset, σ = 1.7 ADU: 1.48);
// the standard deviation of the integers is √(σ² + 1/12), the pixel-to-pixel scatter the
// centroid really sees, rounding included. Detection keeps the MAD (robust to faint stars
// in a tile; its threshold is unchanged). level_error² = (π/2)²·σ²/(9·n) (the median of n
// samples, then the median of 9 tiles) + q²/12 for integer data (q = 1 ADU: the median of
// integers is an integer, an error common to the whole frame of up to ½ ADU).
// On integer frames pixel_noise is at least 1/√12 ADU, the rounding of a star's pixels, even
// where the sky rounds to one value and its measured σ is 0.
#include <vector>

#include "startrail/image/image.h"

namespace startrail {

struct BackgroundOptions {
  int tile_size = 64;         // tile edge, pixels (clamped to the image size)
  int sample_step = 5;        // use every n-th pixel in x and y of a tile (1 = all): 169
                              // samples per 64-px tile, median to ~0.1 σ, σ to ~6 %
  double clip_sigma = 3.0;    // clip samples farther than this many σ from the median
  int clip_iterations = 3;    // clipping passes
  bool median_filter = true;  // 3 × 3 median filter of the tile grid
  // Integer-valued frames: the noise grid (what detection thresholds use, not pixel_noise) is
  // at least this, ADU; 0 = off. Below ~½ ADU the pixels are a few discrete values, not
  // Gaussian noise (the quantisation theorem's condition for treating rounding as added
  // noise is σ ≳ ½ LSB): the paper preset at image_power 20 dB has σ = 0.36 ADU (87 % of the
  // sky one value, 1.8 % one above) and chance clusters of +1 values cross the matched
  // filter's 5σ_f threshold: 125 points of ≤ 4 ADU in 20 frames, none on a star; at 40 dB
  // the clipped samples are all one value, σ = 0, and the threshold 0. With the floor: none
  // in either. Frames with σ ≥ ½ ADU are unaffected.
  double quantized_noise_floor = 0.5;
};

struct BackgroundMap {
  int width = 0, height = 0;  // image size
  int tile_size = 0;
  int tiles_x = 0, tiles_y = 0;
  std::vector<float> level;         // per tile, row-major (tiles_x × tiles_y), ADU
  std::vector<float> noise;         // per tile, 1-σ, ADU
  std::vector<float> pixel_noise;   // per tile, clipped standard deviation (see above), ADU
  std::vector<float> level_error;   // per tile, 1-σ error of level (see above), ADU
  double global_level = 0;          // clipped median of all samples, ADU
  double global_noise = 0;          // clipped 1.4826·MAD of all samples, ADU
  long long invalid_pixels = 0;     // non-finite pixels seen among the samples
  long long samples = 0;            // pixels sampled, finite or not
  long long saturated_samples = 0;  // of them, >= image.info.saturation
  // Per image column: left tile-centre index and fraction toward the next (built by
  // estimate_background; row() computes them on the fly when empty).
  std::vector<int> x_index;
  std::vector<float> x_frac;
  std::vector<int> x_segment_begin;  // first column of each run of equal x_index, then width
  void build_lookup();

  // Interpolated level / noise at pixel (x, y).
  double level_at(double x, double y) const { return interpolate(level, x, y); }
  double noise_at(double x, double y) const { return interpolate(noise, x, y); }
  double pixel_noise_at(double x, double y) const { return interpolate(pixel_noise, x, y); }
  double level_error_at(double x, double y) const { return interpolate(level_error, x, y); }
  // Fills out[0..width) with the interpolated values of row y (no allocation).
  void row(const std::vector<float>& grid, int y, float* out) const;
  // Row y of grid at the tile centres, c[0..tiles_x): row() is c[i] + x_frac[x]·(c[i + 1] −
  // c[i]) with i = x_index[x] (c[0] everywhere when tiles_x is 1).
  void row_profile(const std::vector<float>& grid, int y, float* c) const;
  void level_row(int y, float* out) const { row(level, y, out); }
  void noise_row(int y, float* out) const { row(noise, y, out); }

 private:
  double interpolate(const std::vector<float>& grid, double x, double y) const;
};

// Robust statistics of values (modified in place): clipped median and σ as described above.
struct RobustStats {
  double median = 0;
  double sigma = 0;
  std::size_t used = 0;  // samples left after clipping
  // Standard deviation of the clipped samples, corrected for the truncation of a Gaussian
  // at the final clip bounds (median ± clip_sigma·sigma): the pixel scatter including any
  // quantisation of the values. 0 for fewer than 3 samples.
  double clipped_std = 0;
  double clipped_mean = 0;  // mean of the clipped samples
};
RobustStats robust_stats(std::vector<float>& values, double clip_sigma, int iterations);

// Throws Error for options out of range (tile_size < 4, sample_step < 1, clip_sigma <= 0).
BackgroundMap estimate_background(const Image& image, const BackgroundOptions& options = {});

}  // namespace startrail
