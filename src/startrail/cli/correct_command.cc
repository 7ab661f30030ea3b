// startrail correct: trajectories (CSV) -> corrected star points (CSV: the trajectory columns
// plus x_corr,y_corr,sigma_corr,status), by a correction method chosen with --method.
//
// Methods are rows of kCorrectionMethods below: a name, a one-line description and a
// function from the trajectories and the parsed options to the corrected points and a
// report. A new method (e.g. kinematic) adds its row, its function and, if it needs them,
// its own fields in CorrectArgs and options in add_correct_command.
#include <fmt/format.h>

#include <array>
#include <cstdio>
#include <memory>
#include <string>
#include <string_view>

#include "startrail/cli/commands.h"
#include "startrail/cli/correct_kinematic.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/correct/ellipsoid_model.h"
#include "startrail/track/trajectory.h"

namespace startrail::cli {
namespace {

struct CorrectArgs {
  std::string tracks;
  std::string model;
  std::string out;
  std::string method = "ellipsoid";
  int width = 0, height = 0;  // 0: do not check against the model's image size
  bool quiet = false;
  EllipsoidCorrectOptions ellipsoid;
  KinematicCliOptions kinematic;
};

struct CorrectionRun {
  std::vector<CorrectedPoint> points;  // every input point, in input order
  std::string report;                  // printed unless --quiet
  std::string rates_csv;               // kinematic --rates (written with --out, atomically)
};

struct MethodRow {
  std::string_view name;
  std::string_view description;
  CorrectionRun (*run)(const std::vector<Trajectory>& tracks, const CorrectArgs& args);
};

CorrectionRun run_ellipsoid(const std::vector<Trajectory>& tracks, const CorrectArgs& a) {
  if (a.model.empty())
    throw Error("--method ellipsoid needs --model (a model JSON from `startrail fit`)");
  const EllipsoidModel model = EllipsoidModel::load(a.model);
  if (a.width || a.height) {
    try {
      model.require_image_size(a.width, a.height);
    } catch (const Error& e) {
      throw Error(fmt::format("{}: {}", a.model, e.what()));
    }
  }
  EllipsoidCorrection c;
  try {
    c = model.correct(tracks, a.ellipsoid);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", a.tracks, e.what()));
  }
  CorrectionRun r;
  r.points = std::move(c.points);
  r.report =
      fmt::format("method:            ellipsoid (model {}, {} trajectories, {} x {})\n", a.model,
                  model.trajectories_used(), model.image_width(), model.image_height());
  r.report +=
      fmt::format("epsilon:           {} px\nwindow:            {}\n", a.ellipsoid.epsilon_px,
                  a.ellipsoid.window == 0 ? std::string("whole trajectory")
                                          : fmt::format("{} points", a.ellipsoid.window));
  r.report += c.summary.to_text();
  return r;
}

CorrectionRun run_kinematic_method(const std::vector<Trajectory>& tracks, const CorrectArgs& a) {
  KinematicCliRun k = run_kinematic(tracks, a.tracks, a.kinematic, a.width, a.height);
  return {std::move(k.points), std::move(k.report), std::move(k.rates_csv)};
}

constexpr std::array<MethodRow, 2> kCorrectionMethods{{
    {"ellipsoid",
     "the paper's ellipsoid model: level-set conic intersections within epsilon (needs --model)",
     &run_ellipsoid},
    {"kinematic",
     "one rigid rotation R(t) of the sensor and one direction per star fitted to all "
     "trajectories with the frame times (exposure average, rolling shutter); points at "
     "mid-exposure with σ, rates per frame (needs --camera)",
     &run_kinematic_method},
}};

const MethodRow& find_method(const std::string& name) {
  std::string known;
  for (const auto& m : kCorrectionMethods) {
    if (m.name == name) return m;
    known += fmt::format("{}{}", known.empty() ? "" : ", ", m.name);
  }
  throw Error(fmt::format("--method: unknown correction method '{}' (known: {})", name, known));
}

void run_correct(const CorrectArgs& a) {
  const MethodRow& method = find_method(a.method);
  // Every output checked before any work; both appear together or neither (output_plan.h).
  OutputPlan plan;
  for (const std::string& in : {a.tracks, a.model, a.kinematic.camera}) plan.add_input(in);
  const std::filesystem::path out = plan.add_file("--out", a.out);
  std::filesystem::path rates;
  if (!a.kinematic.rates.empty() && a.method == "kinematic")
    rates = plan.add_file("--rates", a.kinematic.rates);
  const std::vector<Trajectory> tracks = read_trajectories(a.tracks);
  if (tracks.empty()) throw Error(fmt::format("{}: no trajectories (header only)", a.tracks));
  const CorrectionRun r = method.run(tracks, a);
  write_corrected_points(out, r.points);
  if (!rates.empty()) {
    AtomicFile f(rates);
    f.stream() << r.rates_csv;
    f.commit();
  }
  plan.commit();
  if (a.quiet) return;
  std::printf("%s", r.report.c_str());
  std::printf("wrote %s\n", a.out.c_str());
}

}  // namespace

void add_correct_command(CLI::App& app) {
  auto args = std::make_shared<CorrectArgs>();
  std::string methods;
  for (const auto& m : kCorrectionMethods)
    methods += fmt::format("\n  {}: {}", m.name, m.description);
  auto* cmd = app.add_subcommand(
      "correct",
      "Correct the star points of trajectories with a fitted model and write them with "
      "x_corr,y_corr,sigma_corr,status (corrected / no_candidate / not_fitted). The model may "
      "come from another data set of the same sensor (transfer). Methods:" +
          methods);
  cmd->add_option("tracks", args->tracks, "Trajectories CSV (from `startrail track`)")->required();
  cmd->add_option("--out,-o", args->out, "Corrected points CSV to write")->required();
  cmd->add_option("--method", args->method, "Correction method")->capture_default_str();
  cmd->add_option("--model,-m", args->model, "Model JSON (from `startrail fit`)");
  cmd->add_option("--epsilon", args->ellipsoid.epsilon_px,
                  "ellipsoid: keep intersections with |dx| <= eps and |dy| <= eps, px (paper: "
                  "2 simulated, 15 real)")
      ->capture_default_str();
  cmd->add_option("--window", args->ellipsoid.window,
                  "ellipsoid: fit each point's coefficients on this many points of its "
                  "trajectory around it (0: the whole trajectory, the paper's Table 1)")
      ->capture_default_str();
  cmd->add_option("--width", args->width,
                  "Image width of the tracks, px, checked against the model (0: no check; "
                  "points outside the model's image are refused in any case)")
      ->capture_default_str();
  cmd->add_option("--height", args->height, "Image height of the tracks, px")
      ->capture_default_str();
  add_kinematic_options(*cmd, args->kinematic);
  cmd->add_flag("--quiet,-q", args->quiet, "Print nothing");
  cmd->callback([args] { run_correct(*args); });
}

}  // namespace startrail::cli
