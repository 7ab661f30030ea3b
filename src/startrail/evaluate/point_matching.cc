#include "startrail/evaluate/point_matching.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

namespace startrail {
namespace {

bool inside(const TruthStar& s, const PointMatchOptions& o) {
  if (o.image_width <= 0 || o.image_height <= 0) return true;
  const double m = o.border_margin_px - 0.5;
  return s.x_avg >= m && s.y_avg >= m && s.x_avg <= o.image_width - 1 - m &&
         s.y_avg <= o.image_height - 1 - m;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  double pos = q * double(v.size() - 1);
  std::size_t i = static_cast<std::size_t>(pos);
  double f = pos - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

std::size_t bin_of(double vmag, const std::vector<double>& edges) {
  for (std::size_t b = 0; b < edges.size(); ++b)
    if (vmag <= edges[b]) return b;
  return edges.size();  // overflow bin
}

}  // namespace

PointMatchReport match_points_to_truth(const std::vector<StarPoint>& detections,
                                       const std::vector<TruthStar>& truth,
                                       const PointMatchOptions& o) {
  PointMatchReport r;
  r.detections = detections.size();
  r.truth_index.assign(detections.size(), -1);
  std::map<int, std::vector<std::size_t>> det_by_frame, truth_by_frame;
  for (std::size_t i = 0; i < detections.size(); ++i)
    det_by_frame[detections[i].frame].push_back(i);
  for (std::size_t j = 0; j < truth.size(); ++j) truth_by_frame[truth[j].frame].push_back(j);
  std::vector<int> frames;
  for (auto& [f, _] : det_by_frame) frames.push_back(f);
  for (auto& [f, _] : truth_by_frame) frames.push_back(f);
  std::sort(frames.begin(), frames.end());
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  r.frames = frames.size();

  const double r2 = o.match_radius_px * o.match_radius_px;
  std::vector<char> truth_used(truth.size(), 0);
  for (int f : frames) {
    const auto& dets = det_by_frame[f];
    const auto& tru = truth_by_frame[f];
    std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
    for (std::size_t i : dets)
      for (std::size_t j : tru) {
        double dx = detections[i].x - truth[j].x_avg, dy = detections[i].y - truth[j].y_avg;
        double d2 = dx * dx + dy * dy;
        if (d2 <= r2) pairs.emplace_back(d2, i, j);
      }
    std::sort(pairs.begin(), pairs.end());
    for (auto& [d2, i, j] : pairs) {
      if (r.truth_index[i] >= 0 || truth_used[j]) continue;
      r.truth_index[i] = static_cast<long long>(j);
      truth_used[j] = 1;
    }
  }

  std::vector<double> sum2(o.vmag_bins.size() + 1, 0.0);
  r.bins.resize(o.vmag_bins.size() + 1);
  for (std::size_t b = 0; b < r.bins.size(); ++b)
    r.bins[b].vmag_max = b < o.vmag_bins.size() ? o.vmag_bins[b] : INFINITY;
  for (std::size_t j = 0; j < truth.size(); ++j) {
    if (!inside(truth[j], o)) continue;
    r.truth_stars++;
    r.bins[bin_of(truth[j].vmag, o.vmag_bins)].truth++;
  }
  std::vector<double> errors;
  double sx = 0, sy = 0, sxx = 0, syy = 0, smid = 0;
  for (std::size_t i = 0; i < detections.size(); ++i) {
    long long j = r.truth_index[i];
    if (j < 0) {
      r.false_detections++;
      continue;
    }
    const TruthStar& t = truth[static_cast<std::size_t>(j)];
    double dx = detections[i].x - t.x_avg, dy = detections[i].y - t.y_avg;
    sx += dx;
    sy += dy;
    sxx += dx * dx;
    syy += dy * dy;
    double mx = detections[i].x - t.x_mid, my = detections[i].y - t.y_mid;
    smid += mx * mx + my * my;
    errors.push_back(std::hypot(dx, dy));
    if (inside(t, o)) {
      std::size_t b = bin_of(t.vmag, o.vmag_bins);
      r.bins[b].detected++;
      sum2[b] += dx * dx + dy * dy;
      r.matched++;
    }
  }
  const double n = static_cast<double>(errors.size());
  if (n > 0) {
    r.mean_dx_avg_px = sx / n;
    r.mean_dy_avg_px = sy / n;
    r.rms_x_avg_px = std::sqrt(sxx / n);
    r.rms_y_avg_px = std::sqrt(syy / n);
    r.rms_avg_px = std::sqrt((sxx + syy) / n);
    r.rms_mid_px = std::sqrt(smid / n);
    r.median_avg_px = quantile(errors, 0.5);
    r.p95_avg_px = quantile(errors, 0.95);
  }
  for (std::size_t b = 0; b < r.bins.size(); ++b)
    if (r.bins[b].detected)
      r.bins[b].rms_error_px = std::sqrt(sum2[b] / double(r.bins[b].detected));
  return r;
}

std::string PointMatchReport::to_text() const {
  std::string s = fmt::format(
      "frames {}, detections {}, truth stars {}\n"
      "matched {} (completeness {:.4f}), false detections {} ({:.2f} per frame)\n"
      "centroid error vs exposure-averaged truth: RMS {:.4f} px (x {:.4f}, y {:.4f}), "
      "bias ({:+.4f}, {:+.4f}) px, median {:.4f} px, p95 {:.4f} px\n"
      "centroid error vs mid-exposure truth: RMS {:.4f} px\n"
      "  V bin      truth  detected  completeness  RMS px\n",
      frames, detections, truth_stars, matched, completeness(), false_detections, false_per_frame(),
      rms_avg_px, rms_x_avg_px, rms_y_avg_px, mean_dx_avg_px, mean_dy_avg_px, median_avg_px,
      p95_avg_px, rms_mid_px);
  double lo = -INFINITY;
  for (const auto& b : bins) {
    if (b.truth == 0 && b.detected == 0) {
      lo = b.vmag_max;
      continue;
    }
    std::string label = std::isinf(lo)           ? fmt::format("≤ {:.1f}", b.vmag_max)
                        : std::isinf(b.vmag_max) ? fmt::format("> {:.1f}", lo)
                                                 : fmt::format("{:.1f}–{:.1f}", lo, b.vmag_max);
    s += fmt::format("  {:<9} {:>6}  {:>8}  {:>12.4f}  {:>6.4f}\n", label, b.truth, b.detected,
                     b.completeness(), b.rms_error_px);
    lo = b.vmag_max;
  }
  return s;
}

}  // namespace startrail
