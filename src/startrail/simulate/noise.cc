#include "startrail/simulate/noise.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <vector>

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

namespace {

// Exact sampler of a discrete distribution on output values (ADU) by table inversion with a
// guide table: one uniform and about one comparison per draw. Used for the pixels without
// star signal, whose output distribution is the same everywhere in a frame.
class DiscreteSampler {
 public:
  // pmf[i] is the probability of values[i]; both non-empty, same size.
  DiscreteSampler(std::vector<float> values, const std::vector<double>& pmf)
      : values_(std::move(values)) {
    double acc = 0;
    cdf_.reserve(pmf.size());
    for (double p : pmf) cdf_.push_back(acc += p);
    for (double& c : cdf_) c /= acc;
    cdf_.back() = 1.0;
    guide_.resize(cdf_.size());
    std::size_t i = 0;
    for (std::size_t j = 0; j < guide_.size(); ++j) {
      const double level = static_cast<double>(j) / static_cast<double>(guide_.size());
      while (cdf_[i] < level) ++i;
      guide_[j] = static_cast<std::uint32_t>(i);
    }
  }
  float sample(FastRng& rng) const {
    const double u = rng.uniform();
    std::size_t i = guide_[static_cast<std::size_t>(u * static_cast<double>(guide_.size()))];
    while (cdf_[i] < u) ++i;
    return values_[i];
  }

 private:
  std::vector<float> values_;
  std::vector<double> cdf_;
  std::vector<std::uint32_t> guide_;
};

double normal_cdf(double x) { return 0.5 * std::erfc(-x * M_SQRT1_2); }

// Output ADU = clamp(floor(x + bias + ½)), x ~ N(mu, sd²) in ADU: the exact discrete law.
void add_rounded_normal(double mu, double sd, double p_weight, double bias, double hi,
                        std::vector<double>& pmf) {
  if (!(sd > 0)) {
    const double v = std::clamp(std::floor(mu + bias + 0.5), 0.0, hi);
    pmf[static_cast<std::size_t>(v)] += p_weight;
    return;
  }
  const auto lo_k = static_cast<long long>(std::floor(mu + bias - 9 * sd));
  const auto hi_k = static_cast<long long>(std::ceil(mu + bias + 9 * sd));
  for (long long k = lo_k; k <= hi_k; ++k) {
    const double kd = static_cast<double>(k);
    const double p =
        normal_cdf((kd + 0.5 - bias - mu) / sd) - normal_cdf((kd - 0.5 - bias - mu) / sd);
    if (p <= 0) continue;
    const double v = std::clamp(kd, 0.0, hi);
    pmf[static_cast<std::size_t>(v)] += p_weight * p;
  }
}

DiscreteSampler make_sampler(const std::vector<double>& pmf) {
  std::vector<float> values;
  std::vector<double> p;
  for (std::size_t k = 0; k < pmf.size(); ++k)
    if (pmf[k] > 0) {
      values.push_back(static_cast<float>(k));
      p.push_back(pmf[k]);
    }
  return DiscreteSampler(std::move(values), p);
}

// The law of a background-only pixel in physical mode: Poisson(bg) electrons clipped at the
// full well, plus N(0, read²), divided by the gain, plus bias, rounded and clamped.
DiscreteSampler physical_background_sampler(double bg, const SensorOptions& s) {
  std::vector<double> pmf(static_cast<std::size_t>(s.max_adu()) + 1, 0.0);
  const double sq = std::sqrt(std::max(bg, 0.0));
  const auto n_lo = static_cast<long long>(std::max(0.0, std::floor(bg - 12 * sq - 10)));
  const auto n_hi = static_cast<long long>(std::ceil(bg + 12 * sq + 20));
  const double g = s.gain_e_per_adu;
  for (long long n = n_lo; n <= n_hi; ++n) {
    const double nd = static_cast<double>(n);
    const double p =
        bg > 0 ? std::exp(-bg + nd * std::log(bg) - std::lgamma(nd + 1.0)) : (n == 0 ? 1.0 : 0.0);
    if (p < 1e-18) continue;
    add_rounded_normal(std::min(nd, s.full_well_e) / g, s.read_noise_e / g, p, s.bias_adu,
                       s.max_adu(), pmf);
  }
  return make_sampler(pmf);
}

}  // namespace

void apply_sensor_model(Image& img, double background_e, const SensorOptions& sensor,
                        NoiseMode mode, double snr_sigma_adu, FastRng& rng) {
  const double inv_gain = 1.0 / sensor.gain_e_per_adu;
  const double fw = sensor.full_well_e;
  const double hi = sensor.max_adu();
  const double bias = sensor.bias_adu + 0.5;  // + ½ so that floor() rounds
  auto quantize = [&](double adu) {
    return static_cast<float>(std::clamp(std::floor(adu), 0.0, hi));
  };
  // Pixels without star signal all follow one discrete law: sample it directly (exact, and
  // several times faster than drawing Poisson and normal variates per pixel).
  switch (mode) {
    case NoiseMode::kNone:
      for (float& v : img.data) v = quantize(std::min(v + background_e, fw) * inv_gain + bias);
      break;
    case NoiseMode::kSnr: {
      const double sd = snr_sigma_adu;
      std::vector<double> pmf(static_cast<std::size_t>(hi) + 1, 0.0);
      add_rounded_normal(std::min(background_e, fw) * inv_gain, sd, 1.0, sensor.bias_adu, hi, pmf);
      const DiscreteSampler bg = make_sampler(pmf);
      for (float& v : img.data) {
        if (v > 0)
          v = quantize(std::min(v + background_e, fw) * inv_gain + bias + sd * rng.normal());
        else
          v = bg.sample(rng);
      }
      break;
    }
    case NoiseMode::kPhysical: {
      const DiscreteSampler bg_only = physical_background_sampler(background_e, sensor);
      const PoissonTable bg(std::max(0.0, background_e));
      const double rn = sensor.read_noise_e;
      for (float& v : img.data) {
        if (!(v > 0)) {
          v = bg_only.sample(rng);
          continue;
        }
        double e = static_cast<double>(bg.sample(rng)) + static_cast<double>(rng.poisson(v));
        e = std::min(e, fw);
        if (rn > 0) e += rn * rng.normal();
        v = quantize(e * inv_gain + bias);
      }
      break;
    }
  }
}

}  // namespace startrail
