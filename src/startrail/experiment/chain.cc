#include "startrail/experiment/chain.h"

#include <chrono>

#include "startrail/core/parallel.h"
#include "startrail/simulate/frame_renderer.h"

namespace startrail {

ChainResult run_chain(const ScenarioConfig& config, const ChainOptions& options) {
  ChainResult r;
  r.config = config;
  const auto t0 = std::chrono::steady_clock::now();
  const FrameRenderer renderer = FrameRenderer::create(config);
  const std::size_t frames = static_cast<std::size_t>(config.imaging.frames);
  std::vector<std::vector<StarPoint>> points(frames);
  std::vector<std::vector<StarTruth>> truth(frames);
  r.frames.resize(frames);
  parallel_for(
      frames,
      [&](std::size_t i) {
        const int frame = static_cast<int>(i);
        FrameTruth& ft = r.frames[i];
        const Image img = renderer.render(frame, &truth[i], &ft);
        ExtractResult e = extract_star_points(img, options.extract);
        for (StarPoint& p : e.points) {
          p.frame = frame;
          p.time_s = ft.time_s;
        }
        points[i] = std::move(e.points);
      },
      options.threads);
  std::size_t stars = 0;
  for (std::size_t i = 0; i < frames; ++i) {
    r.points.insert(r.points.end(), points[i].begin(), points[i].end());
    stars += truth[i].size();
    for (const StarTruth& s : truth[i]) {
      TruthStar t;
      t.frame = s.frame;
      t.hip = s.hip;
      t.vmag = s.vmag;
      t.x_mid = s.x_mid;
      t.y_mid = s.y_mid;
      t.x_avg = s.x_avg;
      t.y_avg = s.y_avg;
      t.photons = s.photons;
      r.truth.push_back(t);
    }
  }
  r.stars_per_frame = frames ? static_cast<double>(stars) / static_cast<double>(frames) : 0;
  const auto t1 = std::chrono::steady_clock::now();
  r.seconds_simulate_extract = std::chrono::duration<double>(t1 - t0).count();
  r.trajectories = track_star_points(r.points, options.track).trajectories;
  r.seconds_track = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  return r;
}

}  // namespace startrail
