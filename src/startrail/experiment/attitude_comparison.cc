#include "startrail/experiment/attitude_comparison.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <tuple>

#include "startrail/attitude/estimation.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/simulate/aberration.h"
#include "startrail/simulate/observer_velocity.h"

namespace startrail {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// One identified star of one frame, with what every variant shares.
struct MatchedStar {
  std::size_t point = 0;     // index into chain.points
  Eigen::Vector3d inertial;  // catalog direction, aberrated at the frame time
  double sigma_rad = 0;      // the extracted centroid σ over the focal length
  long long truth = -1;      // index into chain.truth (true-positions), -1 if none
};

struct IdentifiedFrame {
  int frame = 0;
  double time_s = 0;
  std::vector<MatchedStar> stars;
};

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
  for (const PositionVariant& m : methods) {
    if (m.name == kUncorrectedVariant || m.name == kTruePositionsVariant)
      throw Error(fmt::format("attitude comparison: '{}' is a reserved variant name", m.name));
    if (!m.points) throw Error(fmt::format("attitude comparison: '{}' has no points", m.name));
  }
  DatasetAttitude out;
  const CameraModel& camera = chain.config.camera;
  for (const FrameTruth& f : chain.frames) out.truth.push_back({f.frame, f.attitude});

  // 1. Identification, once, on every extracted point.
  auto t0 = std::chrono::steady_clock::now();
  SolveOptions so = options.solve;
  ObserverVelocity velocity;
  if (chain.config.imaging.aberration) velocity = scenario_observer_velocity(chain.config);
  so.observer_velocity_km_s = velocity;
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
  out.seconds_identify = seconds_since(t0);

  // solve_sequence groups the points by frame in the order given: a match's `point` indexes
  // that frame's list. The same grouping maps it back to chain.points.
  t0 = std::chrono::steady_clock::now();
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
  std::vector<IdentifiedFrame> frames;
  for (const FrameSolution& s : out.identification) {
    if (!s.solved) continue;
    ++out.frames_identified;
    IdentifiedFrame f;
    f.frame = s.frame;
    f.time_s = s.time_s;
    const std::vector<std::size_t>& in_frame = frame_points.at(s.frame);
    const Eigen::Vector3d v = velocity ? velocity(s.time_s) : Eigen::Vector3d::Zero();
    for (const StarMatch& m : s.matches) {
      if (m.point >= in_frame.size())
        throw Error(fmt::format("attitude comparison: frame {}: match of point {} of {} (internal)",
                                s.frame, m.point, in_frame.size()));
      MatchedStar st;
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
    frames.push_back(std::move(f));
  }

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
    double err2 = 0, common2 = 0, sigma2 = 0;
    int err_n = 0, common_n = 0;
    for (const IdentifiedFrame& f : frames) {
      pairs.clear();
      Eigen::Vector2d err_sum = Eigen::Vector2d::Zero();
      int err_frame = 0;
      for (const MatchedStar& st : f.stars) {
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
      r.mode = "matched";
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
    const double nan = std::numeric_limits<double>::quiet_NaN();
    av.star_error_rms_px = err_n ? std::sqrt(err2 / err_n) : nan;
    av.star_error_common_rms_px = common_n ? std::sqrt(common2 / common_n) : nan;
    av.star_sigma_rms_px = av.stars ? std::sqrt(sigma2 / av.stars) : nan;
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
  out.seconds_estimate = seconds_since(t0);
  return out;
}

}  // namespace startrail
