#pragma once
// A correction method as the experiments see it: fit on some trajectories, correct others,
// return one CorrectedPoint per point to correct. The experiments run a list of them side by
// side on the same data (each becomes a column set in the tables), so another model — the
// kinematic model (correct/kinematic_*), or an attitude-based check — plugs in by adding a
// CorrectionMethod, without touching the experiment code.
#include <functional>
#include <string>
#include <vector>

#include "startrail/correct/corrected_point.h"
#include "startrail/correct/ellipsoid_model.h"
#include "startrail/correct/kinematic_model.h"
#include "startrail/geometry/camera.h"
#include "startrail/track/trajectory.h"

namespace startrail {

struct MethodOutcome {
  // One per point of the trajectories to correct, in their order (trajectory by trajectory,
  // point by point). A method that could not run leaves every point as measured, status
  // not_fitted.
  std::vector<CorrectedPoint> points;
  std::string error;         // why the method could not run (e.g. too few trajectories)
  int fit_trajectories = 0;  // trajectories the fitted model uses
  double seconds_fit = 0;
  double seconds_correct = 0;  // all points; per point = seconds_correct / points.size()
};

struct CorrectionMethod {
  std::string name;         // column suffix in the tables: letters, digits, '-', '_'
  std::string description;  // one line for reports
  std::function<MethodOutcome(const std::vector<Trajectory>& fit_on,
                              const std::vector<Trajectory>& to_correct)>
      run;
};

// Every point of `tracks` as measured, with `status` (what a method that cannot run returns).
std::vector<CorrectedPoint> uncorrected_points(const std::vector<Trajectory>& tracks,
                                               CorrectionStatus status);

// The paper's ellipsoid model (correct/ellipsoid_model.h) with the given options. Fitting
// errors (fewer than 6 usable trajectories, degenerate representative points) become
// MethodOutcome::error, not exceptions.
CorrectionMethod ellipsoid_method(std::string name, EllipsoidFitOptions fit,
                                  EllipsoidCorrectOptions correct);

// The kinematic (rigid-rotation) model (correct/kinematic_model.h) of a sensor's camera and
// timing. It fits the trajectories it corrects themselves (it needs no other data set, no
// catalog), so `fit_on` is not used; fit_trajectories is the number of trajectories it used.
// Fitting errors become MethodOutcome::error, not exceptions.
CorrectionMethod kinematic_method(std::string name, CameraModel camera, KinematicTiming timing,
                                  KinematicOptions options = {});

}  // namespace startrail
