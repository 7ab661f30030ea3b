#include "startrail/evaluate/correction_evaluation.h"

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <utility>

#include "startrail/core/error.h"
#include "startrail/evaluate/point_matching.h"

namespace startrail {
namespace {

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

// Sample variance (n − 1) of d; NaN for n < 2.
double sample_variance(const std::vector<double>& d) {
  if (d.size() < 2) return ErrorSummary::kNaN;
  double mean = 0;
  for (double v : d) mean += v;
  mean /= static_cast<double>(d.size());
  double s = 0;
  for (double v : d) s += (v - mean) * (v - mean);
  return s / static_cast<double>(d.size() - 1);
}

constexpr CorrectionStatus kStatuses[] = {
    CorrectionStatus::kCorrected, CorrectionStatus::kNoCandidate, CorrectionStatus::kNotFitted,
    CorrectionStatus::kModelMisfit};

}  // namespace

nlohmann::json ErrorSummary::to_json() const {
  return {{"n", n},
          {"rms_px", number_or_null(rms_px)},
          {"rms_along_px", number_or_null(rms_along_px)},
          {"rms_across_px", number_or_null(rms_across_px)},
          {"mean_px", number_or_null(mean_px)},
          {"mse_px2", number_or_null(mse_px2)},
          {"paper_metric_px2", number_or_null(paper_metric_px2)},
          {"mean_dx_px", number_or_null(mean_dx_px)},
          {"mean_dy_px", number_or_null(mean_dy_px)}};
}

ErrorSummary summarize_distances(const std::vector<double>& d) {
  ErrorSummary s;
  s.n = d.size();
  if (d.empty()) return s;
  double sum = 0, sum2 = 0;
  for (double v : d) {
    if (!std::isfinite(v) || v < 0)
      throw Error(fmt::format("error distance {} is not a finite distance", v));
    sum += v;
    sum2 += v * v;
  }
  const double n = static_cast<double>(d.size());
  s.mean_px = sum / n;
  s.mse_px2 = sum2 / n;
  s.rms_px = std::sqrt(s.mse_px2);
  s.paper_metric_px2 = sample_variance(d);
  return s;
}

ErrorSummary summarize_errors(const std::vector<ErrorVector>& errors) {
  std::vector<double> d;
  d.reserve(errors.size());
  double along2 = 0, across2 = 0, sx = 0, sy = 0;
  for (const ErrorVector& e : errors) {
    if (!std::isfinite(e.dx) || !std::isfinite(e.dy)) {
      throw Error(fmt::format("error vector ({}, {}) is not finite", e.dx, e.dy));
    }
    if (!(std::fabs(std::hypot(e.ux, e.uy) - 1.0) <= 1e-6)) {
      throw Error(fmt::format("along-track direction ({}, {}) is not a unit vector", e.ux, e.uy));
    }
    const double along = e.dx * e.ux + e.dy * e.uy;
    const double across = -e.dx * e.uy + e.dy * e.ux;
    along2 += along * along;
    across2 += across * across;
    sx += e.dx;
    sy += e.dy;
    d.push_back(std::hypot(e.dx, e.dy));
  }
  ErrorSummary s = summarize_distances(d);
  if (!errors.empty()) {
    const double n = static_cast<double>(errors.size());
    s.rms_along_px = std::sqrt(along2 / n);
    s.rms_across_px = std::sqrt(across2 / n);
    s.mean_dx_px = sx / n;
    s.mean_dy_px = sy / n;
  }
  return s;
}

const CorrectionGroup* CorrectionEvaluation::group(const std::string& name) const {
  for (const CorrectionGroup& g : groups)
    if (g.name == name) return &g;
  return nullptr;
}

double CorrectionEvaluation::fraction_corrected() const {
  const CorrectionGroup* g = group(std::string(to_string(CorrectionStatus::kCorrected)));
  return points && g ? static_cast<double>(g->points) / static_cast<double>(points) : 0.0;
}

std::string CorrectionEvaluation::to_text() const {
  std::string s = fmt::format(
      "points {}, matched to truth {}, unmatched {} (left out); fraction corrected {:.4f}\n",
      points, matched, unmatched, fraction_corrected());
  s += fmt::format(
      "{:<13} {:>7} | {:>8} {:>8} | {:>8} {:>8} | {:>8} {:>8} | {:>8} {:>8} | {:>10} {:>10}\n",
      "group", "n", "RMS bef", "RMS aft", "along b", "along a", "across b", "across a", "mean b",
      "mean a", "paper b", "paper a");
  for (const CorrectionGroup& g : groups) {
    s += fmt::format(
        "{:<13} {:>7} | {:>8.4f} {:>8.4f} | {:>8.4f} {:>8.4f} | {:>8.4f} {:>8.4f} | {:>8.4f} "
        "{:>8.4f} | {:>10.5f} {:>10.5f}\n",
        g.name, g.before.n, g.before.rms_px, g.after.rms_px, g.before.rms_along_px,
        g.after.rms_along_px, g.before.rms_across_px, g.after.rms_across_px, g.before.mean_px,
        g.after.mean_px, g.before.paper_metric_px2, g.after.paper_metric_px2);
  }
  s += "px; paper = sample variance of the error distances, px² (the paper's \"mean square error "
       "of the errors\"); MSE = RMS²\n";
  return s;
}

nlohmann::json CorrectionEvaluation::to_json() const {
  nlohmann::json g = nlohmann::json::object();
  for (const CorrectionGroup& c : groups)
    g[c.name] = {
        {"points", c.points}, {"before", c.before.to_json()}, {"after", c.after.to_json()}};
  return {{"points", points},
          {"matched", matched},
          {"unmatched", unmatched},
          {"fraction_corrected", fraction_corrected()},
          {"groups", g}};
}

CorrectionEvaluation evaluate_correction(const std::vector<CorrectedPoint>& points,
                                         const std::vector<TruthStar>& truth,
                                         const CorrectionEvaluationOptions& o) {
  if (!(o.match_radius_px > 0)) throw Error("correction evaluation: match radius must be > 0");
  std::vector<StarPoint> measured;
  measured.reserve(points.size());
  for (const CorrectedPoint& p : points) {
    if (!std::isfinite(p.x_corr) || !std::isfinite(p.y_corr)) {
      throw Error(fmt::format("corrected point of trajectory {} frame {}: x_corr/y_corr not finite",
                              p.trajectory, p.point.frame));
    }
    measured.push_back(p.point);
  }
  PointMatchOptions mo;
  mo.match_radius_px = o.match_radius_px;
  const PointMatchReport match = match_points_to_truth(measured, truth, mo);

  // (hip, frame) → truth index, for the direction of motion.
  std::map<std::pair<long long, int>, std::size_t> by_star;
  for (std::size_t i = 0; i < truth.size(); ++i) by_star[{truth[i].hip, truth[i].frame}] = i;
  auto pos = [&](const TruthStar& t) {
    return o.truth_at_exposure_average ? std::pair{t.x_avg, t.y_avg} : std::pair{t.x_mid, t.y_mid};
  };
  auto direction = [&](const TruthStar& t, double& ux, double& uy) {
    const TruthStar* prev = nullptr;
    const TruthStar* next = nullptr;
    if (auto it = by_star.find({t.hip, t.frame - 1}); it != by_star.end())
      prev = &truth[it->second];
    if (auto it = by_star.find({t.hip, t.frame + 1}); it != by_star.end())
      next = &truth[it->second];
    const TruthStar& a = prev ? *prev : t;
    const TruthStar& b = next ? *next : t;
    const double dx = b.x_mid - a.x_mid, dy = b.y_mid - a.y_mid, len = std::hypot(dx, dy);
    if (len > 0) {
      ux = dx / len;
      uy = dy / len;
    } else {
      ux = 1;  // a star that does not move: no along-track direction, x is as good as any
      uy = 0;
    }
  };

  CorrectionEvaluation r;
  r.points = points.size();
  std::vector<ErrorVector> all_b, all_a;
  std::map<CorrectionStatus, std::pair<std::vector<ErrorVector>, std::vector<ErrorVector>>> by;
  std::map<CorrectionStatus, std::size_t> count;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const CorrectedPoint& p = points[i];
    ++count[p.status];
    const long long ti = match.truth_index[i];
    if (ti < 0) {
      ++r.unmatched;
      continue;
    }
    ++r.matched;
    const TruthStar& t = truth[static_cast<std::size_t>(ti)];
    EvaluatedPoint e;
    e.index = i;
    e.truth = static_cast<std::size_t>(ti);
    std::tie(e.x_true, e.y_true) = pos(t);
    double ux = 1, uy = 0;
    direction(t, ux, uy);
    e.before = {p.point.x - e.x_true, p.point.y - e.y_true, ux, uy};
    e.after = {p.x_corr - e.x_true, p.y_corr - e.y_true, ux, uy};
    all_b.push_back(e.before);
    all_a.push_back(e.after);
    by[p.status].first.push_back(e.before);
    by[p.status].second.push_back(e.after);
    r.evaluated.push_back(e);
  }
  r.groups.push_back({"all", points.size(), summarize_errors(all_b), summarize_errors(all_a)});
  for (CorrectionStatus st : kStatuses) {
    if (!count.count(st)) continue;
    r.groups.push_back({std::string(to_string(st)), count[st], summarize_errors(by[st].first),
                        summarize_errors(by[st].second)});
  }
  return r;
}

}  // namespace startrail
