#include "startrail/attitude/attitude_file.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {

CameraModel load_camera_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("cannot open camera file '{}'", path.string()));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
  const std::string src = path.string();
  if (!j.is_object() || !j.contains("format") || j["format"] != "startrail.camera")
    throw Error(fmt::format("{}: expected \"format\": \"startrail.camera\"", src));
  if (!j.contains("version") || j["version"] != 1)
    throw Error(fmt::format("{}: expected \"version\": 1", src));
  CameraModel c;
  auto num = [&](const char* key, double& out, bool nullable) {
    if (!j.contains(key)) return;
    const auto& v = j[key];
    if (v.is_null() && nullable) {
      out = std::numeric_limits<double>::quiet_NaN();
      return;
    }
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      throw Error(fmt::format("{}: field '{}': expected a finite number", src, key));
    out = v.get<double>();
  };
  for (const auto& [key, value] : j.items()) {
    static const char* const kKeys[] = {"format",
                                        "version",
                                        "focal_length_mm",
                                        "pixel_pitch_mm",
                                        "width",
                                        "height",
                                        "cx",
                                        "cy",
                                        "k1",
                                        "k2",
                                        "k3",
                                        "p1",
                                        "p2"};
    bool known = false;
    for (const char* k : kKeys) known |= (key == k);
    if (!known) throw Error(fmt::format("{}: unknown field '{}'", src, key));
    (void)value;
  }
  num("focal_length_mm", c.focal_length_mm, false);
  num("pixel_pitch_mm", c.pixel_pitch_mm, false);
  double w = c.width, h = c.height;
  num("width", w, false);
  num("height", h, false);
  if (w != std::floor(w) || h != std::floor(h))
    throw Error(fmt::format("{}: width and height must be integers", src));
  c.width = static_cast<int>(w);
  c.height = static_cast<int>(h);
  num("cx", c.cx, true);
  num("cy", c.cy, true);
  num("k1", c.k1, false);
  num("k2", c.k2, false);
  num("k3", c.k3, false);
  num("p1", c.p1, false);
  num("p2", c.p2, false);
  try {
    c.validate();
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", src, e.what()));
  }
  return c;
}

void save_camera_json(const std::filesystem::path& path, const CameraModel& c) {
  auto nn = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  nlohmann::json j = {{"format", "startrail.camera"},
                      {"version", 1},
                      {"focal_length_mm", c.focal_length_mm},
                      {"pixel_pitch_mm", c.pixel_pitch_mm},
                      {"width", c.width},
                      {"height", c.height},
                      {"cx", nn(c.cx)},
                      {"cy", nn(c.cy)},
                      {"k1", c.k1},
                      {"k2", c.k2},
                      {"k3", c.k3},
                      {"p1", c.p1},
                      {"p2", c.p2}};
  AtomicFile out(path);
  out.stream() << j.dump(2) << "\n";
  out.commit();
}

void write_attitude_csv(const std::filesystem::path& path,
                        const std::vector<FrameSolution>& solutions) {
  AtomicFile out(path);
  auto& os = out.stream();
  os << kAttitudeCsvColumns << "\n";
  for (const auto& s : solutions) {
    std::string reason = s.reason;
    for (char& ch : reason)
      if (ch == ',' || ch == '\n' || ch == '"') ch = ';';
    std::string q = s.solved
                        ? fmt::format("{},{},{},{}", format_number(s.q.w()), format_number(s.q.x()),
                                      format_number(s.q.y()), format_number(s.q.z()))
                        : std::string("nan,nan,nan,nan");
    os << fmt::format(
        "{},{},{},{},{},{:.4f},{},{:.4f},{:.4f},{:.4f},{:.3g},{},{:.4f},{:.4f},{:.4f},{:.4f},{},{},"
        "{},{},{},{},{},{},{},{},{},{},{}\n",
        s.frame, format_number(s.time_s), q, s.matched, s.solved ? "solved" : "no_solution",
        s.residual_arcsec, to_string(s.mode), s.sigma_cross_arcsec, s.sigma_roll_arcsec, s.focal_px,
        s.false_match_probability, s.points, s.time_ms, s.sigma_cross_posterior_arcsec,
        s.sigma_roll_posterior_arcsec, s.reduced_chi2, s.dropped_unresolved, s.dropped_flagged,
        s.dropped_outliers, to_string(s.camera_refined), format_number(s.camera.principal_x()),
        format_number(s.camera.principal_y()), format_number(s.camera.k1),
        format_number(s.camera.k2), format_number(s.camera.k3), format_number(s.camera.p1),
        format_number(s.camera.p2), s.mirrored ? 1 : 0, reason);
  }
  out.commit();
}

std::vector<AttitudeRecord> read_attitude_csv(const std::filesystem::path& path) {
  CsvTable t = CsvTable::read(path);
  const std::size_t cf = t.column("frame"), cs = t.column("status");
  const std::size_t cq[4] = {t.column("q0"), t.column("q1"), t.column("q2"), t.column("q3")};
  auto opt = [&](const char* name) -> long long {
    return t.has_column(name) ? static_cast<long long>(t.column(name)) : -1;
  };
  const long long ct = opt("time_s"), cm = opt("matched"), cr = opt("residual_arcsec"),
                  csc = opt("sigma_cross_arcsec"), csr = opt("sigma_roll_arcsec"),
                  cmode = opt("mode"), cpc = opt("sigma_cross_post_arcsec"),
                  cpr = opt("sigma_roll_post_arcsec"), ccr = opt("camera_refined"),
                  cf_px = opt("focal_px"), ccx = opt("cx_px"), ccy = opt("cy_px"), ck1 = opt("k1"),
                  ck2 = opt("k2"), ck3 = opt("k3"), cp1 = opt("p1"), cp2 = opt("p2"),
                  cmir = opt("mirrored");
  std::vector<AttitudeRecord> out;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    AttitudeRecord a;
    a.frame = static_cast<int>(t.integer(r, cf));
    const std::string& st = t.text(r, cs);
    if (st != "solved" && st != "no_solution")
      throw Error(fmt::format("{}:{}: column 'status': expected solved or no_solution, got '{}'",
                              t.source(), t.line_of(r), st));
    a.solved = st == "solved";
    if (ct >= 0) a.time_s = t.number(r, static_cast<std::size_t>(ct));
    if (a.solved) {
      a.q = Eigen::Quaterniond(t.number(r, cq[0]), t.number(r, cq[1]), t.number(r, cq[2]),
                               t.number(r, cq[3]));
      const double n = a.q.norm();
      if (std::abs(n - 1) > 1e-3)
        throw Error(fmt::format("{}:{}: quaternion norm {} is not 1", t.source(), t.line_of(r), n));
      a.q.normalize();
      if (cm >= 0) a.matched = static_cast<int>(t.integer(r, static_cast<std::size_t>(cm)));
      if (cr >= 0) a.residual_arcsec = t.number(r, static_cast<std::size_t>(cr));
      if (csc >= 0) a.sigma_cross_arcsec = t.number(r, static_cast<std::size_t>(csc));
      if (csr >= 0) a.sigma_roll_arcsec = t.number(r, static_cast<std::size_t>(csr));
      // "nan" (fewer than 2 stars) reads as 0: no prediction for that frame.
      auto finite_or_0 = [&](long long c) {
        const double v = t.number(r, static_cast<std::size_t>(c), true);
        return std::isfinite(v) ? v : 0.0;
      };
      if (cpc >= 0) a.sigma_cross_post_arcsec = finite_or_0(cpc);
      if (cpr >= 0) a.sigma_roll_post_arcsec = finite_or_0(cpr);
      if (ccr >= 0) a.camera_refined = t.text(r, static_cast<std::size_t>(ccr));
      auto num = [&](long long c) { return t.number(r, static_cast<std::size_t>(c)); };
      if (cf_px >= 0) a.focal_px = num(cf_px);
      if (ccx >= 0) a.cx_px = num(ccx);
      if (ccy >= 0) a.cy_px = num(ccy);
      if (ck1 >= 0) a.k1 = num(ck1);
      if (ck2 >= 0) a.k2 = num(ck2);
      if (ck3 >= 0) a.k3 = num(ck3);
      if (cp1 >= 0) a.p1 = num(cp1);
      if (cp2 >= 0) a.p2 = num(cp2);
      if (cmir >= 0) a.mirrored = t.integer(r, static_cast<std::size_t>(cmir)) != 0;
    }
    if (cmode >= 0) a.mode = t.text(r, static_cast<std::size_t>(cmode));
    out.push_back(a);
  }
  return out;
}

}  // namespace startrail
