#pragma once
// What the report needs from an ellipsoid model file (model.json, written by `fit`): the six
// coefficient surfaces and, per trajectory, its representative point and its six fitted
// coefficients. The reader is deliberately tolerant of the spelling (the model's own loader
// in correct/ is the authority on the format): it accepts
//   surfaces:      "surfaces" | "coefficient_surfaces" | "model" | "ellipsoid" — six entries
//                  in the order a, b, c, a', b', c' (an array), or an object keyed by those
//                  names ("a'" also as "a_prime", "ap", "a2"); each entry is [k, m, n, p, q, l]
//                  or an object with those keys (or with "coefficients": [...]).
//   trajectories:  "trajectories": [{ "id" | "trajectory", the representative point as
//                  "x_rep"/"y_rep" | "x_bar"/"y_bar" | "representative": [x, y] or {x, y},
//                  the coefficients as "coefficients": [a, b, c, a', b', c'] or keys a … c' }]
// Surfaces: κ(x, y) = k·x² + m·y² + n·x·y + p·x + q·y + l, x, y in px (METHOD.md step 4).
#include <array>
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

namespace startrail::report {

struct ModelTrajectory {
  int id = 0;
  double x_rep = 0, y_rep = 0;              // representative point, px
  std::array<double, 6> coefficients = {};  // a, b, c (x = a·y² + b·y + c), a', b', c'
};

struct EllipsoidModelFile {
  std::array<std::array<double, 6>, 6> surfaces = {};  // per κ: k, m, n, p, q, l
  std::vector<ModelTrajectory> trajectories;
};

// Throws Error naming the file and the field when the file has no recognisable surfaces or
// a value is not a finite number.
EllipsoidModelFile parse_ellipsoid_model(const nlohmann::json& j, const std::string& source);
EllipsoidModelFile read_ellipsoid_model_file(const std::filesystem::path& path);

}  // namespace startrail::report
