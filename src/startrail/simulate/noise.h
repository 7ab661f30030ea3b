#pragma once
// Sensor model and noise: expected photo-electrons per pixel → digital numbers (ADU).
//
// Noise modes:
//  - physical: electrons = Poisson(background) + Poisson(star signal) (exact Poisson),
//    clipped at the full well, plus Gaussian read noise; ADU = round(e / gain + bias).
//  - snr (the paper's "Gaussian white noise at SNR x dB"): the noise-free image
//    ADU₀ = min(signal + background, full well) / gain + bias plus white Gaussian noise of
//    one σ for the whole frame, rounded. σ follows from the SNR definition chosen by
//    `snr_reference`:
//      mean_peak (default):  SNR_dB = 20·log10(A / σ), A = mean over the frame's stars
//        (those whose exposure-averaged position lies in the image) of each star's own
//        noise-free peak pixel signal above the background, ADU. This is the amplitude
//        (voltage) SNR used for star images: at 5 dB, σ = A / 1.778, so only stars brighter
//        than the frame average stand well above the noise. A frame without stars uses the
//        peak of an unsmeared star of the magnitude limit at a pixel centre.
//      image_power:  SNR_dB = 10·log10(P_s / σ²), P_s = mean over ALL pixels of the
//        squared noise-free signal above the background (ADU²) — MATLAB's
//        awgn(img, snr, 'measured') on the background-free image. With sparse stars this
//        gives far less noise than mean_peak for the same number of dB.
//  - none: the noise-free image, rounded (for tests and truth pictures).
// In every mode ADU values are clamped to [0, 2^bit_depth − 1].
// Speed: pixels without star signal all follow one discrete law of the output ADU (e.g.
// Poisson ⊛ read noise, rounded and clamped), which is tabulated once per frame and sampled
// by inversion — exact, one uniform per pixel; pixels with signal are drawn per pixel.
#include <cstdint>
#include <string>

#include "startrail/image/image.h"
#include "startrail/simulate/fast_random.h"

namespace startrail {

enum class NoiseMode { kNone, kPhysical, kSnr };
enum class SnrReference { kMeanPeak, kImagePower };

std::string to_string(NoiseMode m);                            // "none", "physical", "snr"
std::string to_string(SnrReference r);                         // "mean_peak", "image_power"
NoiseMode noise_mode_from_string(const std::string& s);        // throws Error listing values
SnrReference snr_reference_from_string(const std::string& s);  // throws Error listing values

struct SensorOptions {
  double gain_e_per_adu = 2.0;    // electrons per ADU (> 0)
  double bias_adu = 1000;         // offset added to every pixel, ADU (≥ 0)
  int bit_depth = 16;             // ADC bits, 1..16; values clamp to 2^bits − 1
  double full_well_e = 100000;    // saturation charge, electrons (> 0)
  double dark_current_e_s = 100;  // mean dark current, electrons / pixel / s (≥ 0)
  double read_noise_e = 20;       // read noise σ, electrons (≥ 0)
  // Sky background surface brightness, V mag / arcsec² (zodiacal light + diffuse galactic
  // light in orbit ≈ 22–23). Converted to electrons with the star photometry and the pixel's
  // solid angle. Set a large value (e.g. 99) to switch it off.
  double sky_mag_arcsec2 = 22.5;

  void validate() const;   // Error naming the field
  double max_adu() const;  // 2^bit_depth − 1
  // ADU value at which a pixel is saturated: min(max_adu, bias + full_well / gain).
  double saturation_adu() const;
};

struct NoiseOptions {
  NoiseMode mode = NoiseMode::kPhysical;
  double snr_db = 5.0;  // snr mode only (the paper: 5 dB)
  SnrReference snr_reference = SnrReference::kMeanPeak;
  void validate() const;
};

// σ of the white noise (ADU) for an amplitude reference A (ADU) at snr_db: A / 10^(dB/20).
double snr_sigma_from_amplitude(double amplitude_adu, double snr_db);
// σ (ADU) for a mean signal power P_s (ADU²): sqrt(P_s / 10^(dB/10)).
double snr_sigma_from_power(double power_adu2, double snr_db);

// Converts the expected star signal (electrons per pixel, background excluded) into the
// frame's ADU image, in place. `background_e` is the mean sky + dark electrons per pixel;
// `snr_sigma_adu` is used in snr mode only. Deterministic for a given rng state.
void apply_sensor_model(Image& signal_e, double background_e, const SensorOptions& sensor,
                        NoiseMode mode, double snr_sigma_adu, FastRng& rng);

}  // namespace startrail
