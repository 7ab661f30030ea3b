// ScenarioConfig: presets, JSON round trip, validation with useful messages.
#include "startrail/simulate/scenario.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Scenario, PaperPresetIsThePapersSensor) {
  const ScenarioConfig c = scenario_preset("paper");
  EXPECT_EQ(c.camera.focal_length_mm, 43.3);
  EXPECT_EQ(c.camera.pixel_pitch_mm, 0.015);
  EXPECT_EQ(c.camera.width, 1024);
  EXPECT_EQ(c.camera.height, 1024);
  EXPECT_EQ(c.imaging.mag_limit, 6.0);
  EXPECT_EQ(c.noise.mode, NoiseMode::kSnr);
  EXPECT_EQ(c.noise.snr_db, 5.0);
  EXPECT_EQ(c.attitude.pointing, AttitudeProfileOptions::Pointing::kEarthPointing);
  // 71.4"/px and a ≈ 20.3° field, as METHOD.md states.
  EXPECT_NEAR(c.camera.pixel_scale_arcsec(), 71.45, 0.01);
  EXPECT_NEAR(c.camera.fov_x_deg(), 20.1, 0.3);
}

TEST(Scenario, DatedPresetsShareTheSensorOnDifferentDays) {
  const ScenarioConfig a = scenario_preset("paper-0702"), b = scenario_preset("paper-0712");
  EXPECT_EQ(a.start_utc.substr(0, 10), "2016-07-02");
  EXPECT_EQ(b.start_utc.substr(0, 10), "2016-07-12");
  EXPECT_EQ(a.camera.focal_length_mm, b.camera.focal_length_mm);
  EXPECT_EQ(a.orbit.semi_major_axis_km, b.orbit.semi_major_axis_km);
  EXPECT_EQ(a.orbit.inclination_deg, b.orbit.inclination_deg);
  EXPECT_NEAR(b.start_jd() - a.start_jd(), 10.0, 0.2);
  for (const auto& n : preset_names()) EXPECT_NO_THROW(scenario_preset(n)) << n;
}

TEST(Scenario, UnknownPresetListsTheValidOnes) {
  const std::string msg = error_of([] { scenario_preset("papr"); });
  EXPECT_NE(msg.find("papr"), std::string::npos);
  for (const auto& n : preset_names()) EXPECT_NE(msg.find(n), std::string::npos) << msg;
}

TEST(Scenario, JsonRoundTripIsExact) {
  ScenarioConfig c = scenario_preset("paper-0712");
  c.seed = 12345678901234ull;
  c.camera.cx = 510.25;
  c.camera.k1 = -3.5e-3;
  c.attitude.slew_rate_body = Eigen::Vector3d(0.01, -0.002, 0.003);
  c.attitude.jitter_rad = 2.0 * kArcsecToRad;
  c.imaging.line_time_s = 1.5e-5;
  c.noise.snr_reference = SnrReference::kImagePower;
  const nlohmann::json j = scenario_to_json(c);
  EXPECT_EQ(j["format"], "startrail.scenario");
  EXPECT_EQ(j["version"], 1);
  const ScenarioConfig back = scenario_from_json(nlohmann::json::parse(j.dump()), "mem");
  EXPECT_EQ(scenario_to_json(back).dump(), j.dump());
  EXPECT_EQ(back.seed, c.seed);
  EXPECT_EQ(back.orbit.raan_deg, c.orbit.raan_deg);
  EXPECT_TRUE(std::isnan(back.camera.cy));
  EXPECT_EQ(back.camera.cx, 510.25);
}

TEST(Scenario, SaveAndLoad) {
  const auto dir = std::filesystem::temp_directory_path() / "startrail_scenario_test";
  std::filesystem::create_directories(dir);
  const ScenarioConfig c = scenario_preset("zy3-physical");
  save_scenario(dir / "s.json", c);
  EXPECT_EQ(scenario_to_json(load_scenario(dir / "s.json")).dump(), scenario_to_json(c).dump());
  EXPECT_THROW(load_scenario(dir / "missing.json"), Error);
  // A number beyond double (found by fuzz_scenario): nlohmann throws out_of_range, not a parse
  // error; it must still come out as a startrail::Error naming the file.
  std::ofstream(dir / "huge.json") << "{\"camera\": {\"width\": 2.3e23650898}}";
  try {
    load_scenario(dir / "huge.json");
    ADD_FAILURE() << "a number overflowing double was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("huge.json: not valid JSON"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(Scenario, MinimalJsonUsesDefaultsAndTheZy3Orbit) {
  const auto j = nlohmann::json::parse(
      R"({"format":"startrail.scenario","version":1,"start_utc":"2020-03-01T00:00:00Z"})");
  const ScenarioConfig c = scenario_from_json(j, "min.json");
  EXPECT_NEAR(c.orbit.epoch_jd, c.start_jd(), 1e-9);
  EXPECT_EQ(c.camera.width, 1024);
}

TEST(Scenario, BadInputNamesTheFieldAndExpectation) {
  auto bad = [](const std::function<void(ScenarioConfig&)>& edit) {
    ScenarioConfig c = scenario_preset("paper");
    edit(c);
    return error_of([&] { c.validate(); });
  };
  EXPECT_NE(bad([](ScenarioConfig& c) { c.camera.focal_length_mm = 0; }).find("focal length"),
            std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) { c.imaging.exposure_s = -0.1; }).find("exposure_s"),
            std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) { c.imaging.exposure_s = 2.0; }).find("frame period"),
            std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) { c.orbit.semi_major_axis_km = 6000; }), "");
  EXPECT_NE(bad([](ScenarioConfig& c) { c.orbit.eccentricity = 1.2; }), "");
  EXPECT_NE(bad([](ScenarioConfig& c) { c.imaging.frames = 0; }).find("frames"), std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) { c.start_utc = "yesterday"; }), "");
  EXPECT_NE(bad([](ScenarioConfig& c) { c.photometry.quantum_efficiency = 1.5; }), "");
  EXPECT_EQ(bad([](ScenarioConfig&) {}), "");
  // Physical ranges, checked before anything is allocated.
  EXPECT_NE(bad([](ScenarioConfig& c) { c.camera.width = 100000000; }).find("at most 8192"),
            std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) { c.imaging.psf_sigma_px = 1e6; }).find("psf_sigma_px"),
            std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) { c.noise.snr_db = -100; }).find("snr_db"),
            std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) { c.imaging.line_time_s = 0.01; }).find("line_time_s"),
            std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) {
              c.attitude.slew_rate_body = {0, 0, 1e3};
            }).find("slew_rate"),
            std::string::npos);
  EXPECT_NE(bad([](ScenarioConfig& c) { c.start_utc = "2016-02-30T00:00:00Z"; }), "");

  auto json_err = [](const std::string& text) {
    return error_of([&] { scenario_from_json(nlohmann::json::parse(text), "x.json"); });
  };
  EXPECT_NE(json_err(R"({"format":"other","version":1})").find("format"), std::string::npos);
  EXPECT_NE(json_err(R"({"format":"startrail.scenario","version":2})").find("version"),
            std::string::npos);
  const std::string typo =
      json_err(R"({"format":"startrail.scenario","version":1,"imaging":{"exposure":0.1}})");
  EXPECT_NE(typo.find("imaging.exposure"), std::string::npos) << typo;
  EXPECT_NE(typo.find("x.json"), std::string::npos);
  // orbit.epoch_utc is always checked, also beside epoch_jd, and both must agree.
  EXPECT_NE(json_err(R"({"format":"startrail.scenario","version":1,"orbit":{"epoch_utc":)"
                     R"("2016-02-30T00:00:00Z"}})")
                .find("orbit.epoch_utc"),
            std::string::npos);
  EXPECT_NE(json_err(R"({"format":"startrail.scenario","version":1,"orbit":{"epoch_utc":)"
                     R"("2016-06-01T00:00:00Z","epoch_jd":2457500.5}})")
                .find("differ by"),
            std::string::npos);
  const std::string type =
      json_err(R"({"format":"startrail.scenario","version":1,"imaging":{"frames":"ten"}})");
  EXPECT_NE(type.find("imaging.frames"), std::string::npos) << type;
  EXPECT_NE(
      json_err(R"({"format":"startrail.scenario","version":1,"camera":{"focal_length_mm":-1}})")
          .find("focal"),
      std::string::npos);
}

}  // namespace
}  // namespace startrail
