#pragma once
// The whole measurement chain on one simulated data set, in memory: render every frame of a
// scenario (simulate/), extract its star points (extract/), follow them over the frames
// (track/), and keep the simulator's truth for grading. This is what `startrail simulate`,
// `extract` and `track` do through files, without the files.
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/evaluate/truth.h"
#include "startrail/extract/extractor.h"
#include "startrail/simulate/frame_renderer.h"
#include "startrail/simulate/scenario.h"
#include "startrail/track/tracker.h"
#include "startrail/track/trajectory.h"

namespace startrail {

struct ChainOptions {
  ExtractOptions extract;  // defaults: matched filter, 5σ, centre of gravity
  TrackOptions track;      // tracker defaults
  unsigned threads = 0;    // frames rendered and extracted in parallel (0 = all cores)
};

struct ChainResult {
  ScenarioConfig config;
  std::vector<TruthStar> truth;    // every listed star image of every frame
  std::vector<FrameTruth> frames;  // per frame: time, true attitude and rate (frame order)
  std::vector<StarPoint> points;   // extracted, frame order
  std::vector<Trajectory> trajectories;
  double stars_per_frame = 0;
  double seconds_simulate_extract = 0;  // rendering + extraction, wall
  double seconds_track = 0;
};

// Runs the chain on `config` (its seed, frames, noise). Throws Error for an invalid config or
// a missing star catalog (FrameRenderer::create).
ChainResult run_chain(const ScenarioConfig& config, const ChainOptions& options = {});

}  // namespace startrail
