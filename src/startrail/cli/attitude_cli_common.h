#pragma once
// Shared by the `database`, `attitude` and `solve` commands: the pattern database a command
// uses — loaded from --database (star directions re-propagated to the observation epoch), or
// built in memory from the catalog for the camera.
#include <fmt/format.h>

#include <cstdio>
#include <string>

#include "startrail/attitude/camera_refinement.h"
#include "startrail/attitude/pattern_database.h"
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

}  // namespace startrail::cli
