#pragma once
// Detection: threshold, then 8-connected components of the pixels above it (run-length
// encoding, one pass with union-find over the runs), then rejection of hot pixels /
// single-pixel events and a blend flag. Two ways to threshold (DetectionFilter):
//
//   kNone  the raw image at background + k·σ (local level and σ from a BackgroundMap).
//   kPsf   matched filter: the background-subtracted image convolved with the PSF (a
//          pixel-integrated Gaussian of σ = filter_sigma, truncated at ±3σ, normalised to a
//          sum of 1; separable: one pass along the rows, one along the columns; pixels
//          outside the image and non-finite pixels count as background), thresholded at
//          k·σ_f. σ_f is derived from the kernel weights, not measured: for white noise of
//          σ, σ_f = σ·Σ_ij w_ij² ^ ½ = σ·Σ_i g_i² (g the 1-D weights, Σ g = 1; the 2-D sum of
//          squares of a separable kernel is the square of the 1-D one). It is exact for
//          uncorrelated pixel noise (the test measures it on noise frames); noise correlated
//          between pixels (demosaiced, JPEG or resampled frames) has a larger σ_f than
//          derived, so σ_f is also measured on the frame and used when it exceeds the
//          derived by > 15 % (DetectionResult::correlated_noise_ratio; from 15 % to 30 % the
//          factor applied ramps from 1 to 1.3, so that it has no jump). The factor is at
//          most (m + k·s)/k, m the filtered noise's median and s the larger of the measured σ
//          and its upper tail's, never below 1: skewed noise (8-bit frames with a tone curve,
//          whose long tail is below the level) has its median below the level and does not
//          raise the threshold by its lower tail (detection.cc). Near the
//          border the truncated kernel lowers both signal and noise, so the interior σ_f is
//          conservative there. The filter raises a faint star's SNR by ~1.85× (σ = 1 px) to
//          ~2.3× (σ = 1.2 px) over its peak pixel's, and uses all its pixels instead of
//          needing min_pixels of them above k·σ each: completeness at peak SNR 3/4/5 is
//          0.67/0.99/1.00 instead of 0.00/0.00/0.04 (σ = 1.2 px stars, accuracy_test.cc).
//          Cost: close pairs merge more often (a 6:1 pair 7.8 px apart becomes one blended
//          component), and ~0.65 ms more CPU per 1024² frame (bench_extract: 1.25 vs 0.58 ms
//          with kNone, machine under load).
//          The component's pixels (runs, bounding box, pixel count) are the filtered-image
//          pixels above max(k·σ_f, measure_fraction·filtered peak): the centroid methods then
//          use the ORIGINAL image's pixels there (CoG) or in a window around them (iwcog,
//          gauss, streak). The cut at a fraction of the filtered peak keeps the CoG aperture
//          of a bright star near its size in kNone mode (the filtered blob above k·σ_f is far
//          wider and adds background noise); for faint stars k·σ_f is the cut. Measured CoG
//          RMS (σ = 1.2 px) is below or within 3 % of kNone's at 2000–200000 e⁻; above that the
//          fixed aperture's truncation bias shows (1e6 e⁻: 0.0022 vs 0.0013 px).
//          Peak, saturation, hot-pixel and blend tests use the original image's pixels.
//
// Rejected: components with fewer than min_pixels pixels above the threshold (single-pixel
// events, noise), or more than max_pixels (glare, the Moon); and "hot pixels", by the
// [kPsf and min_pixels: a star whose filtered peak is just above k·σ_f has only 1–2 filtered
// pixels above it, so min_pixels = 3 is what loses the faintest stars. Measured (σ = 5 e⁻
// noise frames, 100 × 1024²; 25 × 20 σ = 1.2 px stars): false detections per frame
// 0.03 / 0.14 / 0.60 and completeness at peak SNR 3 0.68 / 0.80 / 0.87 for min_pixels
// 3 / 2 / 1; on the peer's frame lost_0.png the two isolated stars LOST finds and startrail
// misses are two such components (filtered peaks 6.4 and 5.3 σ_f, 2 and 1 pixels).
// So a smaller component is kept when its filtered peak is >= small_component_sigma
// (6 σ_f): on 60 noise-only 1024² frames (Gaussian σ = 5 on 100, and 8-bit σ = 13 on 25 like
// the peer's) 0 and 1 of the 1–2-pixel components reach 6 σ_f (0.57 and 0.68 per frame reach
// 5 σ_f); on lost_0.png it keeps the 6.4 σ_f star, not the 5.3 σ_f one, and adds no point
// without a true star on the peer's three frames. On the real frames (data/real, no truth)
// it adds 22 and 3 points of 1–2 pixels (mean peak ~830 ADU ≈ 2σ of the raw noise).]
// original image's 3 × 3 pixels about the peak (values above the local background):
// components whose brightest 8-neighbour of the peak is below min_neighbour_fraction of the
// peak, or (kPsf only) whose 4 edge neighbours sum to less than min_cross_fraction of it
// (scaled to 4 at the border) — a star's image, even one sharp as σ = 0.4 px, spreads
// > 10 % into each edge neighbour (> 50 % into the four), a hot pixel or a cosmic-ray hit
// does not. The second test is the noise-robust one (a sum of 4 noise values): it rejects
// the moderate hot pixels (15–50 σ) that the filter turns into PSF-shaped blobs of several
// pixels above k·σ_f; in kNone mode such a pixel has one pixel above k·σ and fails
// min_pixels. Measured (extract_test.cc): all hot pixels ≥ 20σ rejected, 3–8 % of those at
// 10–15σ kept.
// Blended: another local maximum of the component, at least deblend_min_separation pixels
// from the brightest and at least k·σ above the background, from which the straight path to
// the brightest dips by more than max(deblend_contrast_sigma·σ, deblend_contrast_fraction·h)
// (h = the secondary's height above the background). Blends are flagged, not split.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "startrail/extract/background.h"
#include "startrail/image/image.h"

namespace startrail {

enum class DetectionFilter { kNone, kPsf };

// "none", "psf" → filter; nullopt for anything else. The CLI maps a name to the enum once.
std::optional<DetectionFilter> parse_detection_filter(std::string_view name);
std::string_view detection_filter_name(DetectionFilter filter);
std::string detection_filter_names();  // "none|psf", for help texts

// Noise σ of the kPsf filtered image per unit of pixel noise σ (white noise): Σ_i g_i² of
// the normalised 1-D weights, e.g. 0.2710 for σ = 1 px. Throws Error unless sigma > 0.
double psf_filter_noise_factor(double sigma);
// The normalised 1-D weights g_{-r..r}, r = ceil(3σ) (pixel-integrated Gaussian).
std::vector<float> psf_filter_weights(double sigma);

struct DetectionOptions {
  // Threshold in σ of the thresholded image: the raw image's local background σ (kNone) or
  // the filtered image's σ_f (kPsf). Measured false detections on white noise per 1024²
  // frame at 5: 0 (kNone), 0.027 (kPsf, 8 in 300 frames; 0.010 at 5.25, 0.41 at 4.5).
  double sigma_k = 5.0;
  int min_pixels = 3;                      // fewer pixels above the threshold: rejected,
  double small_component_sigma = 6.0;      // unless (kPsf) the filtered peak is >= this many
                                           // σ_f (0 = never; see "kPsf and min_pixels" above)
  int max_pixels = 200000;                 // more pixels: rejected (glare, extended objects)
  double min_neighbour_fraction = 0.05;    // hot-pixel test (see above); 0 disables it
  double deblend_min_separation = 2.0;     // pixels
  double deblend_contrast_sigma = 3.0;     // dip needed, in σ of the background noise
  double deblend_contrast_fraction = 0.2;  // dip needed, fraction of the secondary's height
  DetectionFilter filter = DetectionFilter::kPsf;  // matched filter (see above)
  double filter_sigma = 1.0;                       // kPsf: the kernel's PSF σ, pixels
  double measure_fraction = 0.05;    // kPsf: pixels kept for the centroid: filtered value at
                                     // least this fraction of the component's filtered peak
  double min_cross_fraction = 0.25;  // kPsf hot-pixel test (see above); 0 disables it
  // kPsf: also measure σ_f and use it when the pixel noise is correlated (above); false = the
  // kernel-derived σ_f only, as before.
  bool measure_filtered_noise = true;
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
  double pixel_noise = 0;      // local pixel scatter σ for error propagation, ADU (background.h)
  double level_error = 0;      // 1-σ error of `background`, ADU (background.h)
  bool touches_edge = false;   // bounding box on the image border
  bool saturated = false;      // some pixel >= image.info.saturation
  bool blended = false;        // see above
  double detection_snr = 0;    // peak of the thresholded image in its σ (raw σ or σ_f)
};

struct DetectionResult {
  std::vector<Component> components;  // accepted, in raster order of their first pixel
  int found = 0;                      // all components above the threshold
  int rejected_small = 0;
  int rejected_large = 0;
  int rejected_hot = 0;
  double filtered_noise = 0;  // kPsf: global σ_f of the filtered image, ADU (0 for kNone)
  // kPsf: measured / derived σ_f of the filtered background when the pixel noise is
  // correlated (JPEG, demosaiced or resampled frames) and the ratio exceeds 1.15; σ_f, the
  // threshold and detection_snr then use the derived σ_f × the ratio (× 1 + 2·(ratio − 1.15)
  // for a ratio below 1.3: no jump at 1.15), or × the lower bound above (skewed noise) when
  // that is lower, but never × less than 1. 1 otherwise (white noise).
  double correlated_noise_ratio = 1;
};

// Throws Error for options out of range or a background map of another size.
DetectionResult detect_components(const Image& image, const BackgroundMap& background,
                                  const DetectionOptions& options = {});

}  // namespace startrail
