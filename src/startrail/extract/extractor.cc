#include "startrail/extract/extractor.h"

#include <chrono>
#include <cmath>

namespace startrail {

namespace {

// Two star points for a component that blend splitting resolves into a pair; false (and
// nothing added) otherwise.
bool add_split_pair(const Image& image, const Component& c, const ExtractOptions& o, double time_s,
                    ExtractResult& result) {
  const BlendSplitResult s = split_blend(image, c, o.centroid, o.split);
  result.diagnostics.split_candidates += s.candidate;
  if (!s.split) return false;
  ++result.diagnostics.split;
  for (const SplitStar& star : s.stars) {
    StarPoint p;
    p.time_s = time_s;
    p.x = star.x;
    p.y = star.y;
    p.flux = star.flux;
    p.peak = star.peak;
    p.pixels = c.pixels;
    p.sigma_xy = star.sigma_xy;
    p.flags = kFlagSplit;
    if (c.saturated) p.flags |= kFlagSaturated;
    if (c.touches_edge) p.flags |= kFlagEdge;
    result.points.push_back(p);
  }
  return true;
}

}  // namespace

ExtractResult extract_star_points(const Image& input, const ExtractOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  ExtractResult result;
  ExtractDiagnostics& d = result.diagnostics;
  if (input.empty() || input.width <= 0 || input.height <= 0) {
    d.empty_image = true;
    return result;
  }
  // A saturation override needs its own info; avoid copying the pixels otherwise.
  const Image* image = &input;
  Image with_saturation;
  if (std::isfinite(o.saturation) && o.saturation != input.info.saturation) {
    with_saturation = input;
    with_saturation.info.saturation = o.saturation;
    image = &with_saturation;
  }
  const BackgroundMap bg = estimate_background(*image, o.background);
  d.background = bg.global_level;
  d.noise = bg.global_noise;
  d.invalid_pixels = bg.invalid_pixels;
  // Counted while the background is sampled: the frame's rows are not read again for it.
  d.saturated_fraction =
      bg.samples > 0 ? static_cast<double>(bg.saturated_samples) / static_cast<double>(bg.samples)
                     : 0;
  DetectionResult det = detect_components(*image, bg, o.detection);
  d.components_found = det.found;
  d.rejected_small = det.rejected_small;
  d.rejected_large = det.rejected_large;
  d.rejected_hot = det.rejected_hot;
  d.filtered_noise = det.filtered_noise;
  auto centroider = make_centroider(o.method, o.centroid);
  result.points.reserve(det.components.size());
  const double time_s = image->info.time_s.value_or(0.0);
  const bool split = o.split.enabled && o.method != CentroidMethod::kStreak;
  for (const Component& c : det.components) {
    if (split && add_split_pair(*image, c, o, time_s, result)) continue;
    const CentroidEstimate e = centroider->estimate(*image, c);
    StarPoint p;
    p.frame = 0;
    p.time_s = time_s;
    p.x = e.x;
    p.y = e.y;
    p.flux = e.flux;
    p.peak = c.peak_value - c.background;
    p.pixels = c.pixels;
    p.sigma_xy = e.sigma_xy;
    p.flags = e.flags;
    if (c.saturated) p.flags |= kFlagSaturated;
    if (c.touches_edge) p.flags |= kFlagEdge;
    if (c.blended) {
      p.flags |= kFlagBlended;
      ++d.blended;
    }
    if (e.flags & kFlagFitFailed) ++d.fit_failed;
    p.streak_length = e.streak_length;
    p.streak_angle = e.streak_angle;
    result.points.push_back(p);
  }
  d.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace startrail
