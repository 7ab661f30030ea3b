// startrail fit: trajectories (CSV) -> ellipsoid model (JSON), METHOD.md steps 1–4, printing
// the per-trajectory report (both fits, residuals, consistency, conditioning, refusals).
#include <fmt/format.h>

#include <cstdio>
#include <memory>
#include <string>

#include "startrail/cli/commands.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/correct/ellipsoid_model.h"
#include "startrail/track/trajectory.h"

namespace startrail::cli {
namespace {

struct FitArgs {
  std::string tracks;
  std::string out;
  std::string update;  // an existing model to add the trajectories to
  bool quiet = false;
  EllipsoidFitOptions options;
};

void run_fit(const FitArgs& a) {
  // The output is checked before any work (core/output_plan.h): never an input, a device, …
  OutputPlan plan;
  plan.add_input(a.tracks);
  plan.add_input(a.update);
  const std::filesystem::path out = plan.add_file("--out", a.out);
  const std::vector<Trajectory> tracks = read_trajectories(a.tracks);
  if (tracks.empty()) throw Error(fmt::format("{}: no trajectories (header only)", a.tracks));
  EllipsoidFitSummary summary;
  EllipsoidModel model;
  try {
    if (a.update.empty()) {
      model = EllipsoidModel::fit(tracks, a.options, &summary);
    } else {
      model = EllipsoidModel::load(a.update);
      model.update(tracks, &summary);
    }
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", a.tracks, e.what()));
  }
  model.save(out);
  plan.commit();
  if (a.quiet) return;
  std::printf("%s", summary.to_text().c_str());
  if (!a.update.empty())
    std::printf("updated %s: %d trajectories in the model\n", a.update.c_str(),
                model.trajectories_used());
  std::printf("surfaces (Eq. 2, pixel units): kappa = k x^2 + m y^2 + n xy + p x + q y + l\n");
  for (int k = 0; k < 6; ++k) {
    const auto s = model.surface(k);
    std::printf("  %-2s k=% .4e m=% .4e n=% .4e p=% .4e q=% .4e l=% .4e\n",
                kCoefficientNames[static_cast<std::size_t>(k)], s[0], s[1], s[2], s[3], s[4], s[5]);
  }
  std::printf("wrote %s\n", a.out.c_str());
}

}  // namespace

void add_fit_command(CLI::App& app) {
  auto args = std::make_shared<FitArgs>();
  auto* cmd = app.add_subcommand(
      "fit",
      "Fit the ellipsoid model (Sensors 2018, 18, 4259; docs/METHOD.md steps 1-4) to "
      "trajectories: per trajectory N stratified samples, the bidirectional parabola fits "
      "x(y) and y(x), a representative point; then each of the six coefficients as a quadratic "
      "surface over the image (needs >= 6 usable trajectories). Writes a versioned JSON model "
      "for `startrail correct`.");
  EllipsoidFitOptions& o = args->options;
  cmd->add_option("tracks", args->tracks, "Trajectories CSV (from `startrail track`)")->required();
  cmd->add_option("--out,-o", args->out, "Model JSON to write")->required();
  cmd->add_option("--update", args->update,
                  "Existing model JSON to add these trajectories to (its fit options and image "
                  "size are kept; the result equals one fit over all trajectories)");
  cmd->add_option("--samples,-n", o.samples,
                  "Points sampled per trajectory, one per time stratum (paper: 100 simulated, "
                  "120 real)")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000000));
  cmd->add_option("--seed", o.seed, "Sampling seed (stream = trajectory id)")
      ->capture_default_str();
  cmd->add_option("--min-points", o.min_points, "Shortest usable trajectory, points")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000000));
  cmd->add_option("--consistency-ratio", o.consistency_ratio,
                  "e_x and e_y are consistent within this factor ...")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e9));
  cmd->add_option("--consistency-floor", o.consistency_floor_px,
                  "... or when they differ by at most this, px")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e9));
  cmd->add_option("--max-slope", o.max_slope,
                  "Refuse a trajectory whose x(y) or y(x) fit is steeper than this (nearly "
                  "straight along an axis: ill-conditioned)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e12));
  cmd->add_option("--width", o.image_width, "Image width, px")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--height", o.image_height, "Image height, px")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000000));
  cmd->add_flag("--quiet,-q", args->quiet, "Print nothing");
  cmd->callback([args] { run_fit(*args); });
}

}  // namespace startrail::cli
