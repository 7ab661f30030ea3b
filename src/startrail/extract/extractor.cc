#include "startrail/extract/extractor.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "startrail/extract/component_moments.h"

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

StarPoint component_point(const Component& c, const CentroidEstimate& e, double time_s,
                          ExtractDiagnostics& d) {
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
  return p;
}

// A streaked frame: fragments merged, each group re-centred along the local streak (or, in
// kStreak mode, the merged component fitted). A point whose re-centring fails keeps the
// centroid method's estimate of the (merged) component.
void add_streaked_points(const Image& image, const std::vector<Component>& components,
                         const StreakField& field, const Centroider& centroider,
                         const ExtractOptions& o, double time_s, ExtractResult& result) {
  ExtractDiagnostics& d = result.diagnostics;
  const std::size_t n = components.size();
  std::vector<double> cx(n), cy(n);
  for (std::size_t i = 0; i < n; ++i) {  // the centres of gravity, positions only
    const Component& c = components[i];
    const auto [s, sx, sy] = component_sums(image, c);
    const bool ok = s > 0 && std::isfinite(sx / s) && std::isfinite(sy / s);
    cx[i] = ok ? sx / s : c.peak_x;
    cy[i] = ok ? sy / s : c.peak_y;
  }
  const std::vector<std::vector<int>> groups =
      group_streak_fragments(components, cx, cy, field, o.streaks);
  const bool refit = o.method == CentroidMethod::kStreak;
  for (const std::vector<int>& g : groups) {
    Component c = merge_components(components, g);
    d.streak_merged += static_cast<int>(g.size()) - 1;
    StarPoint p;
    bool centred = false;
    if (!refit && !c.saturated) {
      double x0 = 0, y0 = 0, w = 0;  // start: the members' flux-weighted centre
      for (int i : g) {
        const std::size_t u = static_cast<std::size_t>(i);
        const double f = std::max(1.0, static_cast<double>(components[u].pixels));
        x0 += f * cx[u];
        y0 += f * cy[u];
        w += f;
      }
      const LocalStreak st = field.at(x0 / w, y0 / w, o.streaks.neighbours);
      if (c.blended && o.streaks.retest_blends &&
          streak_explains_maxima(image, c, x0 / w, y0 / w, st, o.detection.sigma_k,
                                 o.detection.deblend_min_separation, o.streaks)) {
        c.blended = false;
        ++d.streak_unblended;
      }
      StreakCentroid sc;  // a whole streak (not sc.ok) keeps the centroid method's estimate
      if (g.size() > 1 ||
          along_extent_px(c, st.ux, st.uy) < st.length + o.streaks.whole_extent_sigma * st.sigma)
        sc = streak_weighted_centroid(image, x0 / w, y0 / w, st, c.background, c.pixel_noise,
                                      c.level_error, o.centroid.gain, o.streaks);
      if (sc.ok) {
        CentroidEstimate e;
        e.x = sc.x;
        e.y = sc.y;
        e.flux = sc.flux;
        e.sigma_xy = sc.sigma_xy;
        e.flags = kFlagStreak;
        e.streak_length = st.length;
        e.streak_angle = st.angle();
        p = component_point(c, e, time_s, d);
        centred = true;
        ++d.streak_centred;
      }
    }
    if (!centred) p = component_point(c, centroider.estimate(image, c), time_s, d);
    if (g.size() > 1) p.flags |= kFlagMerged;
    result.points.push_back(p);
  }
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
  d.correlated_noise_ratio = det.correlated_noise_ratio;
  auto centroider = make_centroider(o.method, o.centroid);
  result.points.reserve(det.components.size());
  const double time_s = image->info.time_s.value_or(0.0);
  // Streaked frames (streak_fragments.h): measured from the bright components; a static
  // frame stops at the gate (mask moments of <= 32 components), its points untouched.
  const StreakField field = measure_streak_field(*image, det.components, o.streaks);
  d.streak_mask_length = field.mask_length;
  d.streak_length = field.length;
  d.streaked = field.streaked;
  if (field.streaked) {
    add_streaked_points(*image, det.components, field, *centroider, o, time_s, result);
  } else {
    const bool split = o.split.enabled && o.method != CentroidMethod::kStreak;
    for (const Component& c : det.components) {
      if (split && add_split_pair(*image, c, o, time_s, result)) continue;
      result.points.push_back(component_point(c, centroider->estimate(*image, c), time_s, d));
    }
  }
  if (o.rough_background_factor > 0 && !bg.noise.empty() && !result.points.empty()) {
    std::vector<float> noise = bg.noise;
    std::nth_element(noise.begin(), noise.begin() + noise.size() / 2, noise.end());
    const double limit = o.rough_background_factor * noise[noise.size() / 2];
    if (limit > 0)
      for (StarPoint& p : result.points) {
        const int x = std::clamp(static_cast<int>(std::lround(p.x)), 0, image->width - 1);
        const int y = std::clamp(static_cast<int>(std::lround(p.y)), 0, image->height - 1);
        if (bg.noise_at(x, y) > limit) {
          p.flags |= kFlagRoughBackground;
          ++d.rough_background;
        }
      }
  }
  d.elapsed_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace startrail
