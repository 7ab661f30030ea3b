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

}  // namespace startrail
