#include "startrail/simulate/noise.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "startrail/core/error.h"

namespace startrail {

std::string to_string(NoiseMode m) {
  switch (m) {
    case NoiseMode::kNone:
      return "none";
    case NoiseMode::kPhysical:
      return "physical";
    case NoiseMode::kSnr:
      return "snr";
  }
  return "?";
}

std::string to_string(SnrReference r) {
  return r == SnrReference::kMeanPeak ? "mean_peak" : "image_power";
}

NoiseMode noise_mode_from_string(const std::string& s) {
  if (s == "none") return NoiseMode::kNone;
  if (s == "physical") return NoiseMode::kPhysical;
  if (s == "snr") return NoiseMode::kSnr;
  throw Error(fmt::format("noise mode: expected one of none, physical, snr; got '{}'", s));
}

SnrReference snr_reference_from_string(const std::string& s) {
  if (s == "mean_peak") return SnrReference::kMeanPeak;
  if (s == "image_power") return SnrReference::kImagePower;
  throw Error(fmt::format("snr reference: expected mean_peak or image_power; got '{}'", s));
}

void SensorOptions::validate() const {
  auto bad = [](const char* field, const std::string& expected, double got) {
    return Error(fmt::format("sensor.{}: expected {}, got {}", field, expected, got));
  };
  if (!(gain_e_per_adu > 0) || !std::isfinite(gain_e_per_adu))
    throw bad("gain_e_per_adu", "> 0", gain_e_per_adu);
  if (!(bias_adu >= 0) || !std::isfinite(bias_adu)) throw bad("bias_adu", "≥ 0", bias_adu);
  if (bit_depth < 1 || bit_depth > 16) throw bad("bit_depth", "1..16", bit_depth);
  if (!(full_well_e > 0) || !std::isfinite(full_well_e))
    throw bad("full_well_e", "> 0", full_well_e);
  if (!(dark_current_e_s >= 0) || !std::isfinite(dark_current_e_s))
    throw bad("dark_current_e_s", "≥ 0", dark_current_e_s);
  if (!(read_noise_e >= 0) || !std::isfinite(read_noise_e))
    throw bad("read_noise_e", "≥ 0", read_noise_e);
  if (!std::isfinite(sky_mag_arcsec2))
    throw bad("sky_mag_arcsec2", "a finite number", sky_mag_arcsec2);
  if (bias_adu >= max_adu())
    throw bad("bias_adu", fmt::format("< {} (2^bits − 1)", max_adu()), bias_adu);
}

double SensorOptions::max_adu() const { return std::ldexp(1.0, bit_depth) - 1.0; }

double SensorOptions::saturation_adu() const {
  return std::min(max_adu(), std::floor(bias_adu + full_well_e / gain_e_per_adu + 0.5));
}

void NoiseOptions::validate() const {
  if (mode == NoiseMode::kSnr && !std::isfinite(snr_db))
    throw Error(fmt::format("noise.snr_db: expected a finite number of dB, got {}", snr_db));
}

double snr_sigma_from_amplitude(double amplitude_adu, double snr_db) {
  return amplitude_adu / std::pow(10.0, snr_db / 20.0);
}

double snr_sigma_from_power(double power_adu2, double snr_db) {
  return std::sqrt(power_adu2 / std::pow(10.0, snr_db / 10.0));
}

void apply_sensor_model(Image& img, double background_e, const SensorOptions& sensor,
                        NoiseMode mode, double snr_sigma_adu, FastRng& rng) {
  const double inv_gain = 1.0 / sensor.gain_e_per_adu;
  const double fw = sensor.full_well_e;
  const double hi = sensor.max_adu();
  const double bias = sensor.bias_adu + 0.5;  // + ½ so that floor() rounds
  auto store = [&](float& v, double adu) {
    v = static_cast<float>(std::clamp(std::floor(adu), 0.0, hi));
  };
  switch (mode) {
    case NoiseMode::kNone:
      for (float& v : img.data) store(v, std::min(v + background_e, fw) * inv_gain + bias);
      break;
    case NoiseMode::kSnr: {
      const double s = snr_sigma_adu;
      for (float& v : img.data)
        store(v, std::min(v + background_e, fw) * inv_gain + bias + s * rng.normal());
      break;
    }
    case NoiseMode::kPhysical: {
      const PoissonTable bg(std::max(0.0, background_e));
      const double rn = sensor.read_noise_e;
      for (float& v : img.data) {
        double e = static_cast<double>(bg.sample(rng));
        if (v > 0) e += static_cast<double>(rng.poisson(v));
        e = std::min(e, fw);
        if (rn > 0) e += rn * rng.normal();
        store(v, e * inv_gain + bias);
      }
      break;
    }
  }
}

}  // namespace startrail
