#pragma once
// Shared by the `database`, `attitude` and `solve` commands: the pattern database a command
// uses — loaded from --database (star directions re-propagated to the observation epoch), or
// built in memory from the catalog for the camera.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>

#include "startrail/attitude/camera_refinement.h"
#include "startrail/attitude/pattern_database.h"
#include "startrail/attitude/star_identifier.h"
#include "startrail/cli/option_checks.h"
#include "startrail/geometry/camera.h"

namespace startrail::cli {

inline PatternDatabase database_for(const std::string& path, const CameraModel& camera,
                                    double max_vmag, double epoch_jyear, bool quiet) {
  if (!path.empty()) {
    PatternDatabase db = PatternDatabase::load(path);
    db.set_epoch(epoch_jyear);
    return db;
  }
  if (!quiet)
    std::fprintf(stderr,
                 "note: no --database given; building one in memory for a %.2f deg field "
                 "(V < %.1f, J%.2f; `startrail database` saves it for reuse)\n",
                 camera.fov_x_deg(), max_vmag, epoch_jyear);
  // A field this small holds only a handful of stars to V 7: the robustness variants below
  // 6° were refused until their database went to V 9 (attitude/README.md, "Small fields").
  if (!quiet && camera.fov_x_deg() < 8.0 && max_vmag < 8.5)
    std::fprintf(stderr,
                 "note: a %.2f deg field needs fainter stars than V %.1f; if it is not solved, "
                 "give --mag 9, or save that database for reuse with `startrail database "
                 "--fov-deg %.2f --mag 9 --out db.bin` (about 10 s, 0.6-0.75 GB)\n",
                 camera.fov_x_deg(), max_vmag, camera.fov_x_deg());
  return build_database_for_camera(camera, max_vmag, epoch_jyear);
}

// CLI11 check of a --refine value (a usage error, exit 2, when malformed).
inline std::string check_camera_refinement(const std::string& text) {
  try {
    parse_camera_parameters(text);
    return {};
  } catch (const std::exception& e) {
    return e.what();
  }
}

// CLI11 check of a --parity value: the names parse_parity accepts (a usage error, exit 2).
inline std::string check_parity(const std::string& text) {
  try {
    parse_parity(text);
    return {};
  } catch (const std::exception& e) {
    return e.what();
  }
}

// Step 7 of the identifier (star_identifier.h): which identified stars the final fit leaves out.
struct ScreeningArgs {
  double unresolved_radius_px = SolveOptions{}.unresolved_radius_px;
  double reject_sigma = SolveOptions{}.reject_sigma;
  bool keep_blended = false, drop_edge = false;
  void apply(SolveOptions& o) const {
    o.unresolved_radius_px = unresolved_radius_px;
    o.reject_sigma = reject_sigma;
    if (keep_blended) o.excluded_flags &= ~static_cast<std::uint32_t>(kFlagBlended);
    if (drop_edge) o.excluded_flags |= kFlagEdge;
  }
};
inline void add_screening_options(CLI::App* cmd, const std::shared_ptr<ScreeningArgs>& a) {
  cmd->add_option("--unresolved-radius", a->unresolved_radius_px,
                  "leave out of the attitude fit a matched star with another catalog star of the "
                  "database closer than this (pixels; at least 2x the point's aperture radius "
                  "sqrt(pixels/pi)): such a pair is one point at its photocentre. 0 = keep all")
      ->check(in_range(0, 1000, "px"))
      ->capture_default_str();
  cmd->add_option("--reject-sigma", a->reject_sigma,
                  "leave out of the attitude fit matched stars whose residual exceeds this many "
                  "times their centroid sigma (the worst first, refitted after each; sigma "
                  "scaled up by the frame's robust scale when all are understated). 0 = none")
      ->check(in_range(0, 1000))
      ->capture_default_str();
  cmd->add_flag("--keep-blended", a->keep_blended,
                "keep points flagged blended (two maxima in one component) in the attitude fit");
  cmd->add_flag("--drop-edge", a->drop_edge,
                "also leave out points flagged as touching the image border");
}

}  // namespace startrail::cli
