#include "startrail/report/model_file.h"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <string>

#include "startrail/core/error.h"

namespace startrail::report {
namespace {

using nlohmann::json;

const std::array<std::vector<std::string>, 6> kNames = {{{"a"},
                                                         {"b"},
                                                         {"c"},
                                                         {"a'", "a_prime", "ap", "a2", "a′"},
                                                         {"b'", "b_prime", "bp", "b2", "b′"},
                                                         {"c'", "c_prime", "cp", "c2", "c′"}}};

double number(const json& v, const std::string& source, const std::string& field) {
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    throw Error(
        fmt::format("{}: field '{}': expected a finite number, got {}", source, field, v.dump()));
  }
  return v.get<double>();
}

const json* named(const json& obj, std::size_t c) {
  if (!obj.is_object()) return nullptr;
  for (const auto& n : kNames[c]) {
    if (obj.contains(n)) return &obj[n];
  }
  return nullptr;
}

std::array<double, 6> six(const json& v, const std::string& source, const std::string& field,
                          bool surface) {
  std::array<double, 6> out{};
  const json* arr = &v;
  if (v.is_object() && v.contains("coefficients")) arr = &v["coefficients"];
  if (arr->is_array()) {
    if (arr->size() != 6) {
      throw Error(
          fmt::format("{}: field '{}': expected 6 numbers, got {}", source, field, arr->size()));
    }
    for (std::size_t i = 0; i < 6; ++i) {
      out[i] = number((*arr)[i], source, fmt::format("{}[{}]", field, i));
    }
    return out;
  }
  if (arr->is_object()) {
    const json& o = *arr;
    static const char* kSurface[6] = {"k", "m", "n", "p", "q", "l"};
    for (std::size_t i = 0; i < 6; ++i) {
      const json* e = nullptr;
      if (surface) {
        if (o.contains(kSurface[i])) e = &o[kSurface[i]];
      } else {
        e = named(o, i);
      }
      if (!e) {
        throw Error(fmt::format("{}: field '{}': no '{}'", source, field,
                                surface ? kSurface[i] : kNames[i][0]));
      }
      out[i] = number(*e, source, field + "." + (surface ? kSurface[i] : kNames[i][0]));
    }
    return out;
  }
  throw Error(fmt::format("{}: field '{}': expected 6 numbers", source, field));
}

}  // namespace

EllipsoidModelFile parse_ellipsoid_model(const json& j, const std::string& source) {
  EllipsoidModelFile m;
  const json* s = nullptr;
  std::string key;
  for (const char* k : {"surfaces", "coefficient_surfaces", "model", "ellipsoid"}) {
    if (j.contains(k)) {
      s = &j[k];
      key = k;
      break;
    }
  }
  if (!s) {
    throw Error(fmt::format("{}: no coefficient surfaces (expected a field 'surfaces')", source));
  }
  for (std::size_t c = 0; c < 6; ++c) {
    const std::string field = fmt::format("{}.{}", key, kNames[c][0]);
    if (s->is_array()) {
      if (s->size() != 6) {
        throw Error(
            fmt::format("{}: field '{}': expected 6 surfaces, got {}", source, key, s->size()));
      }
      m.surfaces[c] = six((*s)[c], source, field, true);
    } else if (const json* e = named(*s, c)) {
      m.surfaces[c] = six(*e, source, field, true);
    } else {
      throw Error(fmt::format("{}: field '{}': missing", source, field));
    }
  }
  if (j.contains("trajectories") && j["trajectories"].is_array()) {
    std::size_t i = 0;
    for (const json& t : j["trajectories"]) {
      const std::string field = fmt::format("trajectories[{}]", i++);
      ModelTrajectory mt;
      if (t.contains("id")) {
        mt.id = static_cast<int>(number(t["id"], source, field + ".id"));
      } else if (t.contains("trajectory")) {
        mt.id = static_cast<int>(number(t["trajectory"], source, field + ".trajectory"));
      }
      if (t.contains("x_rep")) {
        mt.x_rep = number(t["x_rep"], source, field + ".x_rep");
        mt.y_rep = number(t.value("y_rep", json()), source, field + ".y_rep");
      } else if (t.contains("x_bar")) {
        mt.x_rep = number(t["x_bar"], source, field + ".x_bar");
        mt.y_rep = number(t.value("y_bar", json()), source, field + ".y_bar");
      } else {
        const json& r = t.contains("representative") ? t["representative"]
                                                     : t.value("representative_point", json());
        if (r.is_array() && r.size() == 2) {
          mt.x_rep = number(r[0], source, field + ".representative[0]");
          mt.y_rep = number(r[1], source, field + ".representative[1]");
        } else if (r.is_object()) {
          mt.x_rep = number(r.value("x", json()), source, field + ".representative.x");
          mt.y_rep = number(r.value("y", json()), source, field + ".representative.y");
        } else {
          throw Error(fmt::format("{}: field '{}': no representative point", source, field));
        }
      }
      mt.coefficients = six(t, source, field, false);
      m.trajectories.push_back(mt);
    }
  }
  return m;
}

EllipsoidModelFile read_ellipsoid_model_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open", path.string()));
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
  return parse_ellipsoid_model(j, path.string());
}

}  // namespace startrail::report
