#include "startrail/simulate/scenario.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"

namespace startrail {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "startrail.scenario";
constexpr int kVersion = 1;

json quat_json(const Eigen::Quaterniond& q) { return json::array({q.w(), q.x(), q.y(), q.z()}); }
json vec_json(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json nan_null(double v) { return std::isnan(v) ? json(nullptr) : json(v); }

// Reads one JSON object's fields, naming the file and the key path in errors, and complains
// about keys it did not consume (typos).
class ObjectReader {
 public:
  ObjectReader(const json& j, std::string source, std::string path)
      : j_(j), source_(std::move(source)), path_(std::move(path)) {
    if (!j_.is_object()) throw error("", "an object");
  }
  ~ObjectReader() = default;

  Error error(const std::string& key, const std::string& expected) const {
    return Error(fmt::format("{}: {}: expected {}", source_, name(key), expected));
  }
  std::string name(const std::string& key) const {
    if (path_.empty()) return key.empty() ? "top level" : key;
    return key.empty() ? path_ : path_ + "." + key;
  }
  bool has(const std::string& key) const { return j_.contains(key); }
  const json* get(const std::string& key) {
    used_.insert(key);
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  void number(const std::string& key, double& out, bool allow_null_nan = false) {
    const json* v = get(key);
    if (!v) return;
    if (allow_null_nan && v->is_null()) {
      out = std::numeric_limits<double>::quiet_NaN();
      return;
    }
    if (!v->is_number()) throw error(key, allow_null_nan ? "a number or null" : "a number");
    out = v->get<double>();
  }
  void integer(const std::string& key, int& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_number_integer()) throw error(key, "an integer");
    long long x = v->get<long long>();
    if (x < -2147483647LL || x > 2147483647LL) throw error(key, "an integer in int range");
    out = static_cast<int>(x);
  }
  void unsigned64(const std::string& key, std::uint64_t& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<long long>() >= 0))
      throw error(key, "a non-negative integer");
    out = v->get<std::uint64_t>();
  }
  void boolean(const std::string& key, bool& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_boolean()) throw error(key, "true or false");
    out = v->get<bool>();
  }
  void string(const std::string& key, std::string& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_string()) throw error(key, "a string");
    out = v->get<std::string>();
  }
  void quaternion(const std::string& key, Eigen::Quaterniond& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_array() || v->size() != 4 ||
        !std::all_of(v->begin(), v->end(), [](const json& e) { return e.is_number(); }))
      throw error(key, "[q0, q1, q2, q3] (4 numbers, Hamilton scalar-first)");
    out = Eigen::Quaterniond((*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>(),
                             (*v)[3].get<double>());
  }
  void vector3(const std::string& key, Eigen::Vector3d& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_array() || v->size() != 3 ||
        !std::all_of(v->begin(), v->end(), [](const json& e) { return e.is_number(); }))
      throw error(key, "[x, y, z] (3 numbers)");
    out = {(*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>()};
  }
  // Throws for keys not consumed.
  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!used_.count(it.key()))
        throw Error(
            fmt::format("{}: {}: unknown key (check the spelling)", source_, name(it.key())));
  }

 private:
  const json& j_;
  std::string source_, path_;
  std::set<std::string> used_;
};

std::string pointing_name(AttitudeProfileOptions::Pointing p) {
  return p == AttitudeProfileOptions::Pointing::kEarthPointing ? "earth" : "inertial";
}

}  // namespace

double ScenarioConfig::start_jd() const { return julian_date_from_utc(parse_iso8601(start_utc)); }

double ScenarioConfig::catalog_epoch_jyear() const { return julian_epoch(start_jd()); }

void ScenarioConfig::validate() const {
  const std::string where = fmt::format("scenario '{}'", name);
  auto wrap = [&](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", where, e.what()));
    }
  };
  wrap([&] { parse_iso8601(start_utc); });
  wrap([&] { camera.validate(); });
  wrap([&] { photometry.validate(); });
  wrap([&] { sensor.validate(); });
  wrap([&] { noise.validate(); });
  wrap([&] { orbit.validate(); });
  wrap([&] { attitude.validate(); });
  const ImagingOptions& im = imaging;
  auto fail = [&](const char* field, const std::string& expected, double got) {
    return Error(fmt::format("{}: {}: expected {}, got {}", where, field, expected, got));
  };
  if (im.frames < 1 || im.frames > 10000000) throw fail("imaging.frames", "1..1e7", im.frames);
  if (!(im.frame_rate_hz > 0) || !std::isfinite(im.frame_rate_hz))
    throw fail("imaging.frame_rate_hz", "> 0 Hz", im.frame_rate_hz);
  if (!(im.exposure_s > 0) || !std::isfinite(im.exposure_s))
    throw fail("imaging.exposure_s", "> 0 s", im.exposure_s);
  if (im.exposure_s > 1.0 / im.frame_rate_hz * (1 + 1e-12))
    throw fail("imaging.exposure_s",
               fmt::format("≤ the frame period 1/frame_rate_hz = {} s", 1.0 / im.frame_rate_hz),
               im.exposure_s);
  if (camera.width > kMaxImageSidePx || camera.height > kMaxImageSidePx)
    throw Error(
        fmt::format("{}: camera.width x camera.height = {} x {} px: expected at most {} "
                    "px per side (a frame takes 4 bytes per pixel while rendered)",
                    where, camera.width, camera.height, kMaxImageSidePx));
  if (!(im.psf_sigma_px >= kMinPsfSigmaPx && im.psf_sigma_px <= kMaxPsfSigmaPx))
    throw fail("imaging.psf_sigma_px", fmt::format("{} to {} px", kMinPsfSigmaPx, kMaxPsfSigmaPx),
               im.psf_sigma_px);
  if (noise.mode == NoiseMode::kSnr && !(noise.snr_db >= kMinSnrDb && noise.snr_db <= kMaxSnrDb))
    throw fail("noise.snr_db", fmt::format("{} to {} dB", kMinSnrDb, kMaxSnrDb), noise.snr_db);
  if (!(im.mag_limit >= kMinMagLimit && im.mag_limit <= kMaxMagLimit))
    throw fail("imaging.mag_limit", fmt::format("{} to {} mag", kMinMagLimit, kMaxMagLimit),
               im.mag_limit);
  if (!(attitude.slew_rate_body.norm() * kRadToDeg <= kMaxSlewRateDegS))
    throw fail("attitude.slew_rate", fmt::format("at most {} deg/s", kMaxSlewRateDegS),
               attitude.slew_rate_body.norm() * kRadToDeg);
  if (!(im.psf_box_sigmas >= 3) || !std::isfinite(im.psf_box_sigmas))
    throw fail("imaging.psf_box_sigmas", "≥ 3", im.psf_box_sigmas);
  if (!(im.max_substep_px > 0) || !std::isfinite(im.max_substep_px))
    throw fail("imaging.max_substep_px", "> 0 px", im.max_substep_px);
  if (im.max_substeps < 1) throw fail("imaging.max_substeps", "≥ 1", im.max_substeps);
  if (!(im.line_time_s >= 0) || !std::isfinite(im.line_time_s))
    throw fail("imaging.line_time_s", "≥ 0 s", im.line_time_s);
  if (im.line_time_s * camera.height > 1.0 / im.frame_rate_hz * (1 + 1e-12))
    throw fail("imaging.line_time_s",
               fmt::format("≤ frame period / camera.height = {:g} s (every line read within one "
                           "frame period)",
                           1.0 / im.frame_rate_hz / camera.height),
               im.line_time_s);
  if (!std::isfinite(im.mag_limit))
    throw fail("imaging.mag_limit", "a finite magnitude", im.mag_limit);
  if (!(points.centroid_sigma_px >= 0) || !std::isfinite(points.centroid_sigma_px))
    throw fail("points.centroid_sigma_px", "≥ 0 px", points.centroid_sigma_px);
  if (!std::isfinite(points.min_peak_snr))
    throw fail("points.min_peak_snr", "a finite number", points.min_peak_snr);
}

nlohmann::json scenario_to_json(const ScenarioConfig& c) {
  json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["name"] = c.name;
  j["seed"] = c.seed;
  j["start_utc"] = c.start_utc;
  j["catalog_dir"] = c.catalog_dir;
  const CameraModel& m = c.camera;
  j["camera"] = {{"focal_length_mm", m.focal_length_mm},
                 {"pixel_pitch_mm", m.pixel_pitch_mm},
                 {"width", m.width},
                 {"height", m.height},
                 {"cx", nan_null(m.cx)},
                 {"cy", nan_null(m.cy)},
                 {"k1", m.k1},
                 {"k2", m.k2},
                 {"k3", m.k3},
                 {"p1", m.p1},
                 {"p2", m.p2}};
  const PhotometryOptions& p = c.photometry;
  j["photometry"] = {{"photon_flux_v0", p.photon_flux_v0},
                     {"aperture_diameter_mm", p.aperture_diameter_mm},
                     {"quantum_efficiency", p.quantum_efficiency},
                     {"optics_transmission", p.optics_transmission}};
  const SensorOptions& s = c.sensor;
  j["sensor"] = {{"gain_e_per_adu", s.gain_e_per_adu},
                 {"bias_adu", s.bias_adu},
                 {"bit_depth", s.bit_depth},
                 {"full_well_e", s.full_well_e},
                 {"dark_current_e_s", s.dark_current_e_s},
                 {"read_noise_e", s.read_noise_e},
                 {"sky_mag_arcsec2", s.sky_mag_arcsec2}};
  j["noise"] = {{"mode", to_string(c.noise.mode)},
                {"snr_db", c.noise.snr_db},
                {"snr_reference", to_string(c.noise.snr_reference)}};
  const ImagingOptions& im = c.imaging;
  j["imaging"] = {{"frames", im.frames},
                  {"frame_rate_hz", im.frame_rate_hz},
                  {"exposure_s", im.exposure_s},
                  {"psf_sigma_px", im.psf_sigma_px},
                  {"psf_box_sigmas", im.psf_box_sigmas},
                  {"max_substep_px", im.max_substep_px},
                  {"max_substeps", im.max_substeps},
                  {"line_time_s", im.line_time_s},
                  {"mag_limit", im.mag_limit},
                  {"aberration", im.aberration}};
  const KeplerianElements& o = c.orbit;
  j["orbit"] = {{"semi_major_axis_km", o.semi_major_axis_km},
                {"eccentricity", o.eccentricity},
                {"inclination_deg", o.inclination_deg},
                {"raan_deg", o.raan_deg},
                {"arg_perigee_deg", o.arg_perigee_deg},
                {"mean_anomaly_deg", o.mean_anomaly_deg},
                {"epoch_jd", o.epoch_jd},
                {"epoch_utc", format_iso8601(utc_from_julian_date(o.epoch_jd), 3)},
                {"j2_secular", c.orbit_options.j2_secular}};
  const AttitudeProfileOptions& a = c.attitude;
  j["attitude"] = {{"pointing", pointing_name(a.pointing)},
                   {"inertial_attitude", quat_json(a.inertial_attitude)},
                   {"slew_rate_body_deg_s", vec_json(a.slew_rate_body * kRadToDeg)},
                   {"jitter_arcsec", a.jitter_rad * kRadToArcsec},
                   {"jitter_frequency_hz", a.jitter_frequency_hz},
                   {"jitter_seed", a.seed},
                   {"body_to_sensor", quat_json(a.body_to_sensor)}};
  j["points"] = {{"centroid_sigma_px", c.points.centroid_sigma_px},
                 {"min_peak_snr", c.points.min_peak_snr}};
  return j;
}

ScenarioConfig scenario_from_json(const nlohmann::json& j, const std::string& source) {
  ObjectReader top(j, source, "");
  std::string format;
  top.string("format", format);
  if (format != kFormat)
    throw Error(fmt::format("{}: format: expected \"{}\", got \"{}\"", source, kFormat, format));
  int version = 0;
  top.integer("version", version);
  if (version != kVersion)
    throw Error(fmt::format("{}: version: expected {}, got {}", source, kVersion, version));
  ScenarioConfig c;
  top.string("name", c.name);
  top.unsigned64("seed", c.seed);
  top.string("start_utc", c.start_utc);
  top.string("catalog_dir", c.catalog_dir);
  try {
    parse_iso8601(c.start_utc);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: start_utc: {}", source, e.what()));
  }
  if (const json* v = top.get("camera")) {
    ObjectReader r(*v, source, "camera");
    CameraModel& m = c.camera;
    r.number("focal_length_mm", m.focal_length_mm);
    r.number("pixel_pitch_mm", m.pixel_pitch_mm);
    r.integer("width", m.width);
    r.integer("height", m.height);
    r.number("cx", m.cx, true);
    r.number("cy", m.cy, true);
    r.number("k1", m.k1);
    r.number("k2", m.k2);
    r.number("k3", m.k3);
    r.number("p1", m.p1);
    r.number("p2", m.p2);
    r.finish();
  }
  if (const json* v = top.get("photometry")) {
    ObjectReader r(*v, source, "photometry");
    PhotometryOptions& p = c.photometry;
    r.number("photon_flux_v0", p.photon_flux_v0);
    r.number("aperture_diameter_mm", p.aperture_diameter_mm);
    r.number("quantum_efficiency", p.quantum_efficiency);
    r.number("optics_transmission", p.optics_transmission);
    r.finish();
  }
  if (const json* v = top.get("sensor")) {
    ObjectReader r(*v, source, "sensor");
    SensorOptions& s = c.sensor;
    r.number("gain_e_per_adu", s.gain_e_per_adu);
    r.number("bias_adu", s.bias_adu);
    r.integer("bit_depth", s.bit_depth);
    r.number("full_well_e", s.full_well_e);
    r.number("dark_current_e_s", s.dark_current_e_s);
    r.number("read_noise_e", s.read_noise_e);
    r.number("sky_mag_arcsec2", s.sky_mag_arcsec2);
    r.finish();
  }
  if (const json* v = top.get("noise")) {
    ObjectReader r(*v, source, "noise");
    std::string mode = to_string(c.noise.mode), ref = to_string(c.noise.snr_reference);
    r.string("mode", mode);
    r.number("snr_db", c.noise.snr_db);
    r.string("snr_reference", ref);
    try {
      c.noise.mode = noise_mode_from_string(mode);
      c.noise.snr_reference = snr_reference_from_string(ref);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: noise: {}", source, e.what()));
    }
    r.finish();
  }
  if (const json* v = top.get("imaging")) {
    ObjectReader r(*v, source, "imaging");
    ImagingOptions& im = c.imaging;
    r.integer("frames", im.frames);
    r.number("frame_rate_hz", im.frame_rate_hz);
    r.number("exposure_s", im.exposure_s);
    r.number("psf_sigma_px", im.psf_sigma_px);
    r.number("psf_box_sigmas", im.psf_box_sigmas);
    r.number("max_substep_px", im.max_substep_px);
    r.integer("max_substeps", im.max_substeps);
    r.number("line_time_s", im.line_time_s);
    r.number("mag_limit", im.mag_limit);
    r.boolean("aberration", im.aberration);
    r.finish();
  }
  if (const json* v = top.get("orbit")) {
    ObjectReader r(*v, source, "orbit");
    KeplerianElements& o = c.orbit;
    r.number("semi_major_axis_km", o.semi_major_axis_km);
    r.number("eccentricity", o.eccentricity);
    r.number("inclination_deg", o.inclination_deg);
    r.number("raan_deg", o.raan_deg);
    r.number("arg_perigee_deg", o.arg_perigee_deg);
    r.number("mean_anomaly_deg", o.mean_anomaly_deg);
    std::string epoch_utc;
    r.string("epoch_utc", epoch_utc);
    // An epoch_utc given is always checked, and must agree with epoch_jd if both are given.
    double utc_jd = NAN;
    if (!epoch_utc.empty()) {
      try {
        utc_jd = julian_date_from_utc(parse_iso8601(epoch_utc));
      } catch (const Error& e) {
        throw Error(fmt::format("{}: orbit.epoch_utc: {}", source, e.what()));
      }
    }
    if (r.has("epoch_jd")) {
      r.number("epoch_jd", o.epoch_jd);
      if (!std::isnan(utc_jd) && !(std::abs(utc_jd - o.epoch_jd) * 86400.0 < 0.002))
        throw Error(
            fmt::format("{}: orbit.epoch_utc '{}' and orbit.epoch_jd {} differ by {:.3g} s; "
                        "give one of them",
                        source, epoch_utc, o.epoch_jd, (utc_jd - o.epoch_jd) * 86400.0));
    } else if (!std::isnan(utc_jd)) {
      o.epoch_jd = utc_jd;
    } else {
      o.epoch_jd = c.start_jd();
    }
    r.boolean("j2_secular", c.orbit_options.j2_secular);
    r.finish();
  } else {
    c.orbit = zy3_like_orbit(c.start_jd());
  }
  if (const json* v = top.get("attitude")) {
    ObjectReader r(*v, source, "attitude");
    AttitudeProfileOptions& a = c.attitude;
    std::string pointing = pointing_name(a.pointing);
    r.string("pointing", pointing);
    if (pointing == "earth")
      a.pointing = AttitudeProfileOptions::Pointing::kEarthPointing;
    else if (pointing == "inertial")
      a.pointing = AttitudeProfileOptions::Pointing::kInertial;
    else
      throw r.error("pointing", fmt::format("\"earth\" or \"inertial\", got \"{}\"", pointing));
    r.quaternion("inertial_attitude", a.inertial_attitude);
    Eigen::Vector3d slew_deg = a.slew_rate_body * kRadToDeg;
    r.vector3("slew_rate_body_deg_s", slew_deg);
    a.slew_rate_body = slew_deg * kDegToRad;
    double jitter_arcsec = a.jitter_rad * kRadToArcsec;
    r.number("jitter_arcsec", jitter_arcsec);
    a.jitter_rad = jitter_arcsec * kArcsecToRad;
    r.number("jitter_frequency_hz", a.jitter_frequency_hz);
    r.unsigned64("jitter_seed", a.seed);
    r.quaternion("body_to_sensor", a.body_to_sensor);
    r.finish();
  }
  if (const json* v = top.get("points")) {
    ObjectReader r(*v, source, "points");
    r.number("centroid_sigma_px", c.points.centroid_sigma_px);
    r.number("min_peak_snr", c.points.min_peak_snr);
    r.finish();
  }
  top.finish();
  try {
    c.validate();
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", source, e.what()));
  }
  return c;
}

ScenarioConfig load_scenario(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open the scenario file", path.string()));
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number like 1e999
    throw Error(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
  return scenario_from_json(j, path.string());
}

void save_scenario(const std::filesystem::path& path, const ScenarioConfig& c) {
  AtomicFile f(path);
  f.stream() << scenario_to_json(c).dump(2) << "\n";
  f.commit();
}

}  // namespace startrail
