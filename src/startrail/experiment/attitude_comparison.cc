#include "startrail/experiment/attitude_comparison.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <tuple>

#include "startrail/attitude/estimation.h"
#include "startrail/attitude/match_screening.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/simulate/aberration.h"
#include "startrail/simulate/observer_velocity.h"

namespace startrail {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void check_variant_names(const std::vector<PositionVariant>& methods) {
  for (const PositionVariant& m : methods) {
    if (m.name == kUncorrectedVariant || m.name == kTruePositionsVariant)
      throw Error(fmt::format("attitude comparison: '{}' is a reserved variant name", m.name));
    if (!m.points) throw Error(fmt::format("attitude comparison: '{}' has no points", m.name));
  }
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Medians over the solved frames of |total|, |cross|, |roll| error angles, arcsec (NaN if none):
// robust to the few frames that a gross point error dominates.
std::array<double, 3> median_errors(const DatasetAttitude& a, const AttitudeVariant& v) {
  std::map<int, Eigen::Quaterniond> truth;
  for (const TruthAttitude& t : a.truth) truth[t.frame] = t.q;
  std::array<std::vector<double>, 3> e;
  for (const AttitudeRecord& r : v.frames) {
    auto t = truth.find(r.frame);
    if (!r.solved || t == truth.end()) continue;
    const AttitudeError err = attitude_error(r.q, t->second);
    e[0].push_back(err.total_arcsec);
    e[1].push_back(err.cross_boresight_arcsec);
    e[2].push_back(std::abs(err.roll_arcsec));
  }
  std::array<double, 3> m = {kNaN, kNaN, kNaN};
  for (int k = 0; k < 3; ++k) {
    std::vector<double>& x = e[static_cast<std::size_t>(k)];
    if (x.empty()) continue;
    std::sort(x.begin(), x.end());
    const std::size_t n = x.size();
    m[static_cast<std::size_t>(k)] = n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
  }
  return m;
}

}  // namespace

const PatternDatabase& AttitudeDatabaseCache::for_scenario(const ScenarioConfig& config) {
  const std::string camera_key =
      fmt::format("{:.9g}|{}|{}", config.camera.fov_x_deg(), config.catalog_dir, options_.max_vmag);
  const double epoch = config.catalog_epoch_jyear();
  const std::string epoch_key = fmt::format("{}|{:.9g}", camera_key, epoch);
  auto at = at_epoch_.find(epoch_key);
  if (at != at_epoch_.end()) return at->second;
  auto it = built_.find(camera_key);
  if (it == built_.end()) {
    const auto t0 = std::chrono::steady_clock::now();
    PatternDatabaseOptions o;
    o.pattern_stars_per_fov = options_.pattern_stars_per_fov;
    it = built_
             .emplace(camera_key, build_database_for_camera(config.camera, options_.max_vmag, epoch,
                                                            config.catalog_dir, o))
             .first;
    ++builds_;
    seconds_build_ += seconds_since(t0);
  }
  PatternDatabase db = it->second;  // shares the patterns
  if (db.epoch_jyear() != epoch) db.set_epoch(epoch);
  return at_epoch_.emplace(epoch_key, std::move(db)).first->second;
}

const AttitudeVariant* DatasetAttitude::variant(std::string_view name) const {
  for (const AttitudeVariant& v : variants)
    if (v.name == name) return &v;
  return nullptr;
}

DatasetAttitude compare_attitude(const ChainResult& chain,
                                 const std::vector<PositionVariant>& methods,
                                 const PatternDatabase& database,
                                 const AttitudeComparisonOptions& options) {
  check_variant_names(methods);
  return reestimate_attitude(
      chain,
      std::make_shared<const AttitudeStars>(identify_attitude_stars(chain, database, options)),
      methods);
}

AttitudeStars identify_attitude_stars(const ChainResult& chain, const PatternDatabase& database,
                                      const AttitudeComparisonOptions& options) {
  AttitudeStars out;
  out.chain_points = chain.points.size();
  const CameraModel& camera = chain.config.camera;

  // 1. Identification, once, on every extracted point.
  auto t0 = std::chrono::steady_clock::now();
  SolveOptions so = options.solve;
  ObserverVelocity velocity;
  if (chain.config.imaging.aberration) velocity = scenario_observer_velocity(chain.config);
  so.observer_velocity_km_s = velocity;
  // The identification keeps every identified star: step 2 screens them itself, by the same
  // rules (attitude/match_screening.h) but from the measured positions at the camera's focal
  // length, and the same stars for every variant.
  so.unresolved_radius_px = 0;
  so.excluded_flags = 0;
  so.reject_sigma = 0;
  std::vector<std::size_t> used;  // indices into chain.points of the points solved from
  std::vector<StarPoint> input;
  for (std::size_t i = 0; i < chain.points.size(); ++i) {
    if (options.drop_edge_points && (chain.points[i].flags & kFlagEdge)) {
      ++out.points_dropped_edge;
      continue;
    }
    used.push_back(i);
    input.push_back(chain.points[i]);
  }
  out.identification = solve_sequence(input, camera, database, so);

  // solve_sequence groups the points by frame in the order given: a match's `point` indexes
  // that frame's list. The same grouping maps it back to chain.points.
  std::map<int, std::vector<std::size_t>> frame_points;
  for (std::size_t i : used) frame_points[chain.points[i].frame].push_back(i);
  std::map<std::pair<int, long long>, long long> truth_of;  // (frame, hip) → truth; -1 twice
  for (std::size_t i = 0; i < chain.truth.size(); ++i) {
    const TruthStar& t = chain.truth[i];
    if (t.hip <= 0) continue;
    auto [it, fresh] = truth_of.emplace(std::make_pair(t.frame, t.hip), static_cast<long long>(i));
    if (!fresh) it->second = -1;  // two images of one HIP number: ambiguous
  }
  const double focal_px = camera.focal_px();
  out.focal_px = focal_px;
  // Catalog stars with a neighbour within unresolved_radius_px (computed once per star).
  std::map<std::uint32_t, bool> unresolved;
  const double unresolved_rad = options.unresolved_radius_px / focal_px;
  std::vector<std::size_t> scratch;
  OutlierRejectionOptions reject;
  reject.k_sigma = options.reject_sigma;
  reject.min_keep = 3;
  reject.robust_scale = true;
  std::vector<DirectionPair> fit;
  auto is_unresolved = [&](std::uint32_t star) {
    auto [it, fresh] = unresolved.emplace(star, false);
    if (fresh)
      it->second = has_catalog_neighbour(database.catalog(), star, unresolved_rad, scratch);
    return it->second;
  };
  for (FrameSolution& s : out.identification) {
    if (!s.solved) continue;
    ++out.frames_identified;
    AttitudeStars::Frame f;
    f.frame = s.frame;
    f.time_s = s.time_s;
    const std::vector<std::size_t>& in_frame = frame_points.at(s.frame);
    const Eigen::Vector3d v = velocity ? velocity(s.time_s) : Eigen::Vector3d::Zero();
    for (const StarMatch& m : s.matches) {
      if (m.point >= in_frame.size())
        throw Error(fmt::format("attitude comparison: frame {}: match of point {} of {} (internal)",
                                s.frame, m.point, in_frame.size()));
      if (is_unresolved(m.star)) {
        ++out.stars_dropped_unresolved;
        ++s.dropped_unresolved;
        continue;
      }
      if (options.drop_blended_points && (chain.points[in_frame[m.point]].flags & kFlagBlended)) {
        ++out.stars_dropped_blended;
        ++s.dropped_flagged;
        continue;
      }
      AttitudeStars::Star st;
      st.point = in_frame[m.point];
      const Eigen::Vector3d& u = database.unit(m.star);
      st.inertial = v.squaredNorm() > 0 ? aberrate(u, v) : u;
      const double sigma_px = chain.points[st.point].sigma_xy > 0 ? chain.points[st.point].sigma_xy
                                                                  : so.default_sigma_px;
      st.sigma_rad = sigma_px / focal_px;
      auto t = truth_of.find({s.frame, m.hip});
      if (t != truth_of.end()) st.truth = t->second;
      f.stars.push_back(st);
    }
    // Outliers: matched stars whose residual from the fit of the measured positions exceeds
    // reject_sigma × their σ, removed one at a time (the worst first, then refit), the same
    // stars left out of every variant.
    if (options.reject_sigma > 0) {
      fit.clear();
      for (const AttitudeStars::Star& st : f.stars) {
        const StarPoint& p = chain.points[st.point];
        fit.push_back({camera.pixel_to_direction({p.x, p.y}), st.inertial, st.sigma_rad});
      }
      const OutlierRejection r = reject_outliers(fit, reject);
      if (r.count > 0) {
        std::size_t kept = 0;
        for (std::size_t i = 0; i < f.stars.size(); ++i)
          if (!r.rejected[i]) f.stars[kept++] = f.stars[i];
        f.stars.resize(kept);
        out.stars_rejected += r.count;
        s.dropped_outliers = r.count;
      }
    }
    out.frames.push_back(std::move(f));
  }
  out.seconds_identify = seconds_since(t0);
  return out;
}

DatasetAttitude reestimate_attitude(const ChainResult& chain,
                                    std::shared_ptr<const AttitudeStars> stars,
                                    const std::vector<PositionVariant>& methods) {
  check_variant_names(methods);
  if (!stars || stars->chain_points != chain.points.size())
    throw Error(
        "attitude comparison: the identified stars are not of this data set (identify it first)");
  const auto t0 = std::chrono::steady_clock::now();
  const CameraModel& camera = chain.config.camera;
  DatasetAttitude out;
  for (const FrameTruth& f : chain.frames) out.truth.push_back({f.frame, f.attitude});
  static_cast<AttitudeStarCounts&>(out) = *stars;
  out.seconds_identify = stars->seconds_identify;
  const double focal_px = stars->focal_px;

  // Positions of every variant, per extracted point.
  std::vector<Eigen::Vector2d> measured(chain.points.size());
  std::map<std::tuple<int, double, double>, std::size_t> index_of;
  for (std::size_t i = 0; i < chain.points.size(); ++i) {
    const StarPoint& p = chain.points[i];
    measured[i] = {p.x, p.y};
    index_of.emplace(std::make_tuple(p.frame, p.x, p.y), i);
  }
  struct Positions {
    std::string name;
    std::vector<Eigen::Vector2d> px;  // empty: true positions
  };
  std::vector<Positions> variants;
  variants.push_back({kUncorrectedVariant, measured});
  for (const PositionVariant& m : methods) {
    Positions v{m.name, measured};
    for (const CorrectedPoint& c : *m.points) {
      if (c.status != CorrectionStatus::kCorrected) continue;
      auto it = index_of.find(std::make_tuple(c.point.frame, c.point.x, c.point.y));
      if (it == index_of.end()) {
        ++out.corrected_unmatched;
        continue;
      }
      v.px[it->second] = {c.x_corr, c.y_corr};
    }
    variants.push_back(std::move(v));
  }
  variants.push_back({kTruePositionsVariant, {}});

  // 2. Re-estimation per variant from the same stars; 3. grading.
  std::vector<DirectionPair> pairs;
  for (const Positions& pv : variants) {
    AttitudeVariant av;
    av.name = pv.name;
    double err2 = 0, common2 = 0, sigma2 = 0, post_c2 = 0, post_r2 = 0, chi2_sum = 0;
    int err_n = 0, common_n = 0, post_n = 0;
    for (const AttitudeStars::Frame& f : stars->frames) {
      pairs.clear();
      Eigen::Vector2d err_sum = Eigen::Vector2d::Zero();
      int err_frame = 0;
      for (const AttitudeStars::Star& st : f.stars) {
        Eigen::Vector2d px;
        if (pv.px.empty()) {
          if (st.truth < 0) {
            ++out.true_missing;
            continue;
          }
          const TruthStar& t = chain.truth[static_cast<std::size_t>(st.truth)];
          px = {t.x_mid, t.y_mid};
        } else {
          px = pv.px[st.point];
        }
        ++av.stars;
        if (px != measured[st.point]) ++av.stars_moved;
        if (st.truth >= 0) {
          const TruthStar& t = chain.truth[static_cast<std::size_t>(st.truth)];
          const Eigen::Vector2d e = px - Eigen::Vector2d(t.x_mid, t.y_mid);
          err2 += e.squaredNorm();
          err_sum += e;
          ++err_n;
          ++err_frame;
        }
        sigma2 += st.sigma_rad * st.sigma_rad * focal_px * focal_px;
        pairs.push_back({camera.pixel_to_direction(px), st.inertial, st.sigma_rad});
      }
      if (err_frame > 0) {
        common2 += (err_sum / err_frame).squaredNorm();
        ++common_n;
      }
      const AttitudeEstimate est = quest(pairs);
      AttitudeRecord r;
      r.frame = f.frame;
      r.time_s = f.time_s;
      r.solved = est.valid;
      r.q = est.q;
      r.matched = static_cast<int>(pairs.size());
      r.sigma_cross_arcsec = est.sigma_cross_arcsec();
      r.sigma_roll_arcsec = est.sigma_roll_arcsec();
      r.sigma_cross_post_arcsec = est.sigma_cross_posterior_arcsec();
      r.sigma_roll_post_arcsec = est.sigma_roll_posterior_arcsec();
      r.mode = "matched";
      if (est.valid && std::isfinite(est.reduced_chi2())) {
        post_c2 += std::pow(est.sigma_cross_posterior_arcsec(), 2);
        post_r2 += std::pow(est.sigma_roll_posterior_arcsec(), 2);
        chi2_sum += est.reduced_chi2();
        ++post_n;
      }
      if (est.valid) {
        double sum2 = 0;
        for (const DirectionPair& d : pairs) {
          const double a = angle_between(d.sensor, est.q * d.inertial) * kRadToArcsec;
          sum2 += a * a;
        }
        r.residual_arcsec = std::sqrt(sum2 / static_cast<double>(pairs.size()));
      }
      av.frames.push_back(r);
    }
    av.star_error_rms_px = err_n ? std::sqrt(err2 / err_n) : kNaN;
    av.star_error_common_rms_px = common_n ? std::sqrt(common2 / common_n) : kNaN;
    av.star_sigma_rms_px = av.stars ? std::sqrt(sigma2 / av.stars) : kNaN;
    av.posterior_cross_rms_arcsec = post_n ? std::sqrt(post_c2 / post_n) : kNaN;
    av.posterior_roll_rms_arcsec = post_n ? std::sqrt(post_r2 / post_n) : kNaN;
    av.reduced_chi2_mean = post_n ? chi2_sum / post_n : kNaN;
    av.evaluation = evaluate_attitude(av.frames, out.truth);
    out.variants.push_back(std::move(av));
  }
  // Paired per frame: how often a variant's error is below the uncorrected one's.
  std::map<int, Eigen::Quaterniond> truth_q;
  for (const TruthAttitude& t : out.truth) truth_q[t.frame] = t.q;
  const AttitudeVariant& before = out.variants.front();
  for (std::size_t k = 0; k < out.variants.size(); ++k) {
    AttitudeVariant& av = out.variants[k];
    if (k == 0) {
      av.fraction_frames_improved = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    int both = 0, better = 0;
    for (std::size_t i = 0; i < av.frames.size(); ++i) {
      const AttitudeRecord& a = av.frames[i];
      const AttitudeRecord& b = before.frames[i];
      auto t = truth_q.find(a.frame);
      if (!a.solved || !b.solved || t == truth_q.end()) continue;
      ++both;
      if (attitude_error(a.q, t->second).total_arcsec < attitude_error(b.q, t->second).total_arcsec)
        ++better;
    }
    av.fraction_frames_improved =
        both ? static_cast<double>(better) / both : std::numeric_limits<double>::quiet_NaN();
  }
  out.stars = std::move(stars);
  out.seconds_estimate = seconds_since(t0);
  return out;
}

std::vector<std::pair<std::string, double>> attitude_values(const DatasetAttitude& a,
                                                            const AttitudeVariant& v) {
  const AttitudeEvaluation& e = v.evaluation;
  const std::array<double, 3> med = median_errors(a, v);
  const bool any = e.solved > 0;
  auto def = [any](double x) { return any ? x : kNaN; };
  const double mean_q = (e.mean_abs_q[0] + e.mean_abs_q[1] + e.mean_abs_q[2] + e.mean_abs_q[3]) / 4;
  std::vector<std::pair<std::string, double>> out = {
      {"fraction_solved", e.fraction_solved},
      {"matched_per_frame",
       v.frames.empty() ? kNaN
                        : static_cast<double>(v.stars) / static_cast<double>(v.frames.size())},
      {"fraction_stars_moved",
       v.stars ? static_cast<double>(v.stars_moved) / static_cast<double>(v.stars) : kNaN},
      {"mean_abs_q0", def(e.mean_abs_q[0])},
      {"mean_abs_q1", def(e.mean_abs_q[1])},
      {"mean_abs_q2", def(e.mean_abs_q[2])},
      {"mean_abs_q3", def(e.mean_abs_q[3])},
      {"mean_abs_q", def(mean_q)},
      {"total_mean_arcsec", def(e.total.mean)},
      {"total_rms_arcsec", def(e.total.rms)},
      {"total_p95_arcsec", def(e.total.p95)},
      {"total_median_arcsec", med[0]},
      {"cross_mean_arcsec", def(e.cross.mean)},
      {"cross_rms_arcsec", def(e.cross.rms)},
      {"cross_p95_arcsec", def(e.cross.p95)},
      {"cross_median_arcsec", med[1]},
      {"roll_mean_arcsec", def(e.roll.mean)},
      {"roll_rms_arcsec", def(e.roll.rms)},
      {"roll_p95_arcsec", def(e.roll.p95)},
      {"roll_median_arcsec", med[2]},
      {"predicted_cross_rms_arcsec", def(e.predicted_cross_rms)},
      {"predicted_roll_rms_arcsec", def(e.predicted_roll_rms)},
      {"wrong_over_1deg", static_cast<double>(e.worse_than_1_deg)},
      {"fraction_frames_improved", v.fraction_frames_improved},
      {"star_error_rms_px", v.star_error_rms_px},
      {"star_error_common_rms_px", v.star_error_common_rms_px},
      {"star_sigma_rms_px", v.star_sigma_rms_px},
  };
  const AttitudeVariant* before = a.variant(kUncorrectedVariant);
  const bool paired = before && before->evaluation.solved > 0 && any;
  const AttitudeEvaluation* b = before ? &before->evaluation : nullptr;
  const double before_q =
      b ? (b->mean_abs_q[0] + b->mean_abs_q[1] + b->mean_abs_q[2] + b->mean_abs_q[3]) / 4 : kNaN;
  out.emplace_back("total_rms_change_arcsec", paired ? e.total.rms - b->total.rms : kNaN);
  out.emplace_back("cross_rms_change_arcsec", paired ? e.cross.rms - b->cross.rms : kNaN);
  out.emplace_back("roll_rms_change_arcsec", paired ? e.roll.rms - b->roll.rms : kNaN);
  out.emplace_back("mean_abs_q_change", paired ? mean_q - before_q : kNaN);
  // The covariance against the measured error: a-posteriori σ (reduced-χ² scaled), mean
  // χ²/ν, and measured RMS / predicted RMS for both (1 = the covariance is right).
  auto ratio = [](double num, double den) { return den > 0 ? num / den : kNaN; };
  out.emplace_back("posterior_cross_rms_arcsec", def(v.posterior_cross_rms_arcsec));
  out.emplace_back("posterior_roll_rms_arcsec", def(v.posterior_roll_rms_arcsec));
  out.emplace_back("reduced_chi2_mean", def(v.reduced_chi2_mean));
  out.emplace_back("cross_over_predicted", def(ratio(e.cross.rms, e.predicted_cross_rms)));
  out.emplace_back("roll_over_predicted", def(ratio(e.roll.rms, e.predicted_roll_rms)));
  out.emplace_back("cross_over_posterior", def(ratio(e.cross.rms, v.posterior_cross_rms_arcsec)));
  out.emplace_back("roll_over_posterior", def(ratio(e.roll.rms, v.posterior_roll_rms_arcsec)));
  return out;
}

std::vector<FrameSolution> variant_solutions(const DatasetAttitude& a, const AttitudeVariant& v) {
  std::map<int, const AttitudeRecord*> by_frame;
  for (const AttitudeRecord& r : v.frames) by_frame[r.frame] = &r;
  std::vector<FrameSolution> out;
  if (!a.stars) return out;
  for (const FrameSolution& id : a.stars->identification) {
    FrameSolution s = id;
    s.matches.clear();
    auto it = by_frame.find(id.frame);
    if (id.solved && (it == by_frame.end() || !it->second->solved)) {
      s.solved = false;
      s.reason = "re-estimation failed (degenerate geometry)";
    }
    if (s.solved) {
      const AttitudeRecord& r = *it->second;
      s.q = r.q;
      s.matched = r.matched;
      s.residual_arcsec = r.residual_arcsec;
      s.sigma_cross_arcsec = r.sigma_cross_arcsec;
      s.sigma_roll_arcsec = r.sigma_roll_arcsec;
      // The re-estimation's a-posteriori σ and χ²/ν (not the identification's fit).
      s.sigma_cross_posterior_arcsec = r.sigma_cross_post_arcsec;
      s.sigma_roll_posterior_arcsec = r.sigma_roll_post_arcsec;
      s.reduced_chi2 = r.sigma_cross_arcsec > 0
                           ? std::pow(r.sigma_cross_post_arcsec / r.sigma_cross_arcsec, 2)
                           : std::numeric_limits<double>::quiet_NaN();
      s.focal_px = a.focal_px;
      // Re-estimated with the scenario's camera (nothing fitted; the identification's focal
      // length refinement is not used).
      s.camera.focal_length_mm = a.focal_px * s.camera.pixel_pitch_mm;
      s.camera_refined = CameraParameters{.focal = false};
    }
    out.push_back(std::move(s));
  }
  return out;
}

std::string attitude_table(const DatasetAttitude& a) {
  std::string s = fmt::format(
      "{} of {} frames identified ({} edge points left out); every row re-estimated from the "
      "same matched stars and weights, only the positions differ; arcsec\n",
      a.frames_identified, a.truth.size(), a.points_dropped_edge);
  s += fmt::format("{:<15} {:>6} {:>10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}\n", "points",
                   "moved", "mean|dq|", "total RMS", "cross RMS", "roll RMS", "cross md", "roll md",
                   "star err", "better");
  for (const AttitudeVariant& v : a.variants) {
    std::map<std::string, double> x;
    for (const auto& [k, val] : attitude_values(a, v)) x[k] = val;
    s += fmt::format(
        "{:<15} {:>6.3f} {:>10.2e} {:>9.3f} {:>9.3f} {:>9.3f} {:>9.3f} {:>9.3f} {:>9.4f} {:>9}\n",
        v.name, x["fraction_stars_moved"], x["mean_abs_q"], x["total_rms_arcsec"],
        x["cross_rms_arcsec"], x["roll_rms_arcsec"], x["cross_median_arcsec"],
        x["roll_median_arcsec"], x["star_error_rms_px"],
        std::isnan(x["fraction_frames_improved"])
            ? std::string("-")
            : fmt::format("{:.3f}", x["fraction_frames_improved"]));
  }
  return s;
}

}  // namespace startrail
