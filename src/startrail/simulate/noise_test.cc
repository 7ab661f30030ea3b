// The sensor model: measured means and noise levels against the configured physics.
#include "startrail/simulate/noise.h"

#include <gtest/gtest.h>

#include <cmath>

#include "startrail/core/error.h"

namespace startrail {
namespace {

struct Stats {
  double mean = 0, sd = 0;
};
Stats stats(const Image& img) {
  double s = 0, s2 = 0;
  for (float v : img.data) {
    s += v;
    s2 += double(v) * v;
  }
  const double n = static_cast<double>(img.data.size());
  return {s / n, std::sqrt(s2 / n - (s / n) * (s / n))};
}

TEST(Noise, SnrDefinitionIsTheAmplitudeRatioInDecibels) {
  EXPECT_NEAR(snr_sigma_from_amplitude(100.0, 20.0), 10.0, 1e-12);
  EXPECT_NEAR(snr_sigma_from_amplitude(1.0, 5.0), 1.0 / 1.7782794100389228, 1e-12);
  EXPECT_NEAR(snr_sigma_from_power(100.0, 20.0), 1.0, 1e-12);
}

TEST(Noise, PhysicalModeMeanAndVariance) {
  SensorOptions s;
  s.gain_e_per_adu = 1.0;
  s.bias_adu = 1000;
  s.read_noise_e = 5;
  Image img(512, 512, 0.0f);
  FastRng rng(1, 0);
  apply_sensor_model(img, 100.0, s, NoiseMode::kPhysical, 0, rng);
  const Stats st = stats(img);
  // Poisson(100) + N(0, 5²), rounded: mean 1100, variance 100 + 25 + 1/12.
  EXPECT_NEAR(st.mean, 1100.0, 0.1);
  EXPECT_NEAR(st.sd, std::sqrt(125.0 + 1.0 / 12), 0.05 * std::sqrt(125.0));
  // Gain 4 e-/ADU: variance in ADU² = (100 + 25)/16 (+ rounding).
  s.gain_e_per_adu = 4.0;
  Image img4(512, 512, 0.0f);
  apply_sensor_model(img4, 100.0, s, NoiseMode::kPhysical, 0, rng);
  const Stats st4 = stats(img4);
  EXPECT_NEAR(st4.mean, 1025.0, 0.05);
  EXPECT_NEAR(st4.sd, std::sqrt(125.0 / 16 + 1.0 / 12), 0.05 * std::sqrt(125.0 / 16));
}

TEST(Noise, PhysicalModeShotNoiseOfTheSignal) {
  SensorOptions s;
  s.gain_e_per_adu = 1.0;
  s.bias_adu = 100;
  s.read_noise_e = 0;
  Image img(400, 400, 2500.0f);  // signal 2500 e- in every pixel, no background
  FastRng rng(2, 0);
  apply_sensor_model(img, 0.0, s, NoiseMode::kPhysical, 0, rng);
  const Stats st = stats(img);
  EXPECT_NEAR(st.mean, 2600.0, 0.5);
  EXPECT_NEAR(st.sd, 50.0, 2.5);
}

TEST(Noise, SaturationAndAdcRange) {
  SensorOptions s;
  s.gain_e_per_adu = 2.0;
  s.bias_adu = 1000;
  s.full_well_e = 50000;
  s.read_noise_e = 0;
  Image img(4, 1, 1e7f);
  FastRng rng(3, 0);
  apply_sensor_model(img, 0.0, s, NoiseMode::kPhysical, 0, rng);
  for (float v : img.data) EXPECT_EQ(v, 1000 + 25000);
  EXPECT_EQ(s.saturation_adu(), 26000);
  s.bit_depth = 12;
  s.bias_adu = 100;
  Image img12(4, 1, 1e7f);
  apply_sensor_model(img12, 0.0, s, NoiseMode::kNone, 0, rng);
  for (float v : img12.data) EXPECT_EQ(v, 4095);
  EXPECT_EQ(s.saturation_adu(), 4095);
}

TEST(Noise, SnrModeAddsWhiteNoiseOfTheGivenSigma) {
  SensorOptions s;
  s.gain_e_per_adu = 1.0;
  s.bias_adu = 5000;
  Image img(512, 512, 0.0f);
  FastRng rng(4, 0);
  apply_sensor_model(img, 10.0, s, NoiseMode::kSnr, 40.0, rng);
  const Stats st = stats(img);
  EXPECT_NEAR(st.mean, 5010.0, 0.5);
  EXPECT_NEAR(st.sd, 40.0, 0.02 * 40);
}

TEST(Noise, NoneModeRoundsTheExpectedValue) {
  SensorOptions s;
  s.gain_e_per_adu = 2.0;
  s.bias_adu = 10;
  Image img(3, 1, 0.0f);
  img.data = {0.0f, 3.0f, 100.4f};
  FastRng rng(5, 0);
  apply_sensor_model(img, 1.0, s, NoiseMode::kNone, 0, rng);
  EXPECT_EQ(img.data[0], 11);  // 10 + 0.5 → rounds half up
  EXPECT_EQ(img.data[1], 12);
  EXPECT_EQ(img.data[2], 61);  // 10 + 50.7
}

TEST(Noise, ValidationNamesTheField) {
  SensorOptions s;
  s.gain_e_per_adu = 0;
  try {
    s.validate();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gain_e_per_adu"), std::string::npos);
  }
  s = {};
  s.bit_depth = 17;
  EXPECT_THROW(s.validate(), Error);
  EXPECT_THROW(noise_mode_from_string("loud"), Error);
  EXPECT_EQ(noise_mode_from_string("snr"), NoiseMode::kSnr);
  EXPECT_EQ(snr_reference_from_string("image_power"), SnrReference::kImagePower);
}

}  // namespace
}  // namespace startrail
