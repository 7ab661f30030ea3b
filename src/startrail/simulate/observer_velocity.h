#pragma once
// The observer's velocity of a scenario, for stellar aberration: the Earth's heliocentric
// velocity plus the satellite's ECI velocity of the scenario's orbit (aberration.h), km/s,
// J2000 axes, at a time in seconds after the scenario's start_utc. This is the velocity the
// renderer aberrates the catalog with (frame_renderer.cc, at each frame's time), so an
// attitude solved against catalog directions aberrated with it is the simulator's true
// attitude (truth_frames.csv), not the one relative to mean places.
#include <Eigen/Core>
#include <functional>

#include "startrail/simulate/scenario.h"

namespace startrail {

using ObserverVelocity = std::function<Eigen::Vector3d(double time_s)>;

// Validates the scenario (Error for an impossible orbit). The function owns its orbit and
// attitude profile (copies are cheap and thread-safe to call).
ObserverVelocity scenario_observer_velocity(const ScenarioConfig& config);

}  // namespace startrail
