#include "startrail/simulate/observer_velocity.h"

#include <memory>

#include "startrail/geometry/time.h"
#include "startrail/simulate/aberration.h"
#include "startrail/simulate/attitude_profile.h"
#include "startrail/simulate/orbit.h"

namespace startrail {

ObserverVelocity scenario_observer_velocity(const ScenarioConfig& config) {
  config.validate();
  // The same profile (orbit and start) as FrameRenderer's, so the velocities are identical.
  auto profile = std::make_shared<const AttitudeProfile>(
      config.attitude, KeplerOrbit(config.orbit, config.orbit_options), config.start_jd());
  const double jd0 = config.start_jd();
  return [profile, jd0](double t) {
    return observer_velocity_km_s(jd0 + t / kSecondsPerDay, profile->orbit_state(t).velocity_km_s);
  };
}

}  // namespace startrail
