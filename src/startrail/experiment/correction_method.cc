#include "startrail/experiment/correction_method.h"

#include <fmt/format.h>

#include <chrono>

#include "startrail/core/error.h"

namespace startrail {

std::vector<CorrectedPoint> uncorrected_points(const std::vector<Trajectory>& tracks,
                                               CorrectionStatus status) {
  std::vector<CorrectedPoint> out;
  for (const Trajectory& t : tracks) {
    for (const StarPoint& p : t.points) {
      CorrectedPoint c;
      c.trajectory = t.id;
      c.point = p;
      c.x_corr = p.x;
      c.y_corr = p.y;
      c.status = status;
      out.push_back(c);
    }
  }
  return out;
}

CorrectionMethod ellipsoid_method(std::string name, EllipsoidFitOptions fit,
                                  EllipsoidCorrectOptions correct) {
  CorrectionMethod m;
  m.name = std::move(name);
  m.description = fmt::format("ellipsoid model, N = {}, epsilon = {} px, window = {}", fit.samples,
                              correct.epsilon_px,
                              correct.window ? std::to_string(correct.window) + " points"
                                             : std::string("whole trajectory"));
  m.run = [fit, correct](const std::vector<Trajectory>& fit_on,
                         const std::vector<Trajectory>& to_correct) {
    MethodOutcome o;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      const EllipsoidModel model = EllipsoidModel::fit(fit_on, fit);
      const auto t1 = std::chrono::steady_clock::now();
      o.seconds_fit = std::chrono::duration<double>(t1 - t0).count();
      o.fit_trajectories = model.trajectories_used();
      EllipsoidCorrection c = model.correct(to_correct, correct);
      o.seconds_correct =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      o.points = std::move(c.points);
    } catch (const Error& e) {
      o.error = e.what();
      o.points = uncorrected_points(to_correct, CorrectionStatus::kNotFitted);
    }
    return o;
  };
  return m;
}

CorrectionMethod kinematic_method(std::string name, CameraModel camera, KinematicTiming timing,
                                  KinematicOptions options) {
  CorrectionMethod m;
  m.name = std::move(name);
  m.description = fmt::format(
      "kinematic model (rigid rotation, exposure {} s, line time {} s), fitted on the corrected "
      "trajectories themselves",
      timing.exposure_s, timing.line_time_s);
  m.run = [camera, timing, options](const std::vector<Trajectory>& /*fit_on*/,
                                    const std::vector<Trajectory>& to_correct) {
    MethodOutcome o;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      KinematicResult r = correct_kinematic(to_correct, camera, timing, options);
      o.seconds_fit = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      int used = 0;
      for (const Trajectory& t : to_correct) used += t.size() >= 2 ? 1 : 0;
      o.fit_trajectories = used;
      o.points = std::move(r.points);
    } catch (const Error& e) {
      o.error = e.what();
      o.points = uncorrected_points(to_correct, CorrectionStatus::kNotFitted);
    }
    return o;
  };
  return m;
}

}  // namespace startrail
