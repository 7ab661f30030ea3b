#pragma once
// Rendering of (smeared) star images: a Gaussian point spread function integrated exactly
// over each pixel's area (differences of erf at the pixel edges), summed along the star's
// path over the exposure.
//
// A path is a list of positions, each carrying an equal share of the star's flux: the
// positions at the midpoints of K equal sub-intervals of the exposure (midpoint rule). With
// the pixel-area integration the intensity centroid of a rendered isolated star equals the
// mean of its path positions (up to the flux outside the rendering box, < 1e−6 at 5σ) for
// σ ≳ 0.7 px; an undersampled PSF shows the physical pixel-phase error, of amplitude
// ≈ exp(−2π²σ²)/π px (0.014 px at σ = 0.4, 3e−10 px at σ = 1).
//
// Pixel convention (DESIGN.md): x right, y down, centre of the top-left pixel at (0, 0);
// pixel (i, j) covers [i − ½, i + ½] × [j − ½, j + ½].
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "startrail/image/image.h"

namespace startrail {

// The rendered image of one star within its box (clipped to the image).
struct StarStamp {
  int x0 = 0, y0 = 0;         // top-left pixel of the box
  int nx = 0, ny = 0;         // box size; 0 when the star falls wholly outside the image
  std::vector<float> values;  // row-major nx × ny, same units as `flux`
  double peak = 0;            // highest pixel value of the stamp
  double sum = 0;             // sum of the stamp (≤ flux: light outside the image is lost)
};

struct PsfRenderOptions {
  double sigma_px = 1.0;    // Gaussian PSF standard deviation, pixels (> 0)
  double box_sigmas = 5.0;  // render within ±box_sigmas·σ of each path position (≥ 3)
};

// Renders `flux` spread equally over the positions of `path` (non-empty) into a stamp of a
// width × height image. Throws Error for an empty path or bad options.
StarStamp render_star_stamp(const std::vector<Eigen::Vector2d>& path, double flux,
                            const PsfRenderOptions& options, int width, int height);
// Adds the stamp onto the image (which must be the size the stamp was rendered for).
void add_stamp(Image& image, const StarStamp& stamp);

// Midpoint samples of the straight segment from (x0, y0) to (x1, y1) at most max_step_px
// apart (at least one sample; a zero-length segment gives one).
std::vector<Eigen::Vector2d> straight_path(double x0, double y0, double x1, double y1,
                                           double max_step_px = 0.2);

// --- A simple synthetic star field for tests of other stages (extraction, tracking) ------

struct SyntheticStar {
  std::vector<Eigen::Vector2d> path;  // e.g. straight_path(...) or a single position
  double flux = 0;                    // total signal, ADU
  // The truth: the mean of the path = the exposure-averaged position.
  Eigen::Vector2d mean_position() const;
};

struct SyntheticNoise {
  double background = 0;      // constant added to every pixel, ADU
  double gaussian_sigma = 0;  // additive white Gaussian noise, ADU (0 = none)
  bool poisson = false;       // Poisson shot noise on signal + background (values as counts)
  std::uint64_t seed = 1;     // random stream (same seed → same image)
  bool quantize = false;      // round to integers and clamp to [0, 65535]
};

// A width × height image with the given stars (PSF σ = psf_sigma_px) and noise.
Image render_stars(int width, int height, const std::vector<SyntheticStar>& stars,
                   double psf_sigma_px, const SyntheticNoise& noise = {});

}  // namespace startrail
