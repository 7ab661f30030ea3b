#include "startrail/track/tracker.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "startrail/core/error.h"
#include "startrail/track/assignment.h"
#include "startrail/track/motion_model.h"

namespace startrail {
namespace {

// Pairs with cost (d / r)² <= 1 are worth making; see assignment.h.
constexpr double kPairLimit = 2.0;

struct Track {
  std::size_t serial = 0;                // creation order
  std::vector<const StarPoint*> points;  // hits, in frame order
  bool confirmed = false;
  bool alive = true;
  std::size_t coasts = 0;  // frames missed between hits
  int last_frame() const { return points.back()->frame; }
};

struct Prediction {
  Eigen::Vector2d position;
  double radius;
};

void check_points(const std::vector<StarPoint>& points) {
  for (std::size_t i = 0; i < points.size(); ++i) {
    const StarPoint& p = points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.time_s))
      throw Error(
          fmt::format("star point #{} (frame {}): x, y and time_s must be finite, got "
                      "x={} y={} time_s={}",
                      i + 1, p.frame, p.x, p.y, p.time_s));
    if (p.frame < 0)
      throw Error(fmt::format("star point #{}: frame {} is negative", i + 1, p.frame));
  }
}

}  // namespace

void validate(const TrackOptions& o) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw Error(fmt::format("track option {}: expected a finite value > 0, got {}", name, v));
  };
  auto non_negative = [](double v, const char* name) {
    if (!(v >= 0) || !std::isfinite(v))
      throw Error(fmt::format("track option {}: expected a finite value >= 0, got {}", name, v));
  };
  positive(o.gate_px, "gate_px");
  non_negative(o.gate_sigmas, "gate_sigmas");
  non_negative(o.gate_growth_px, "gate_growth_px");
  positive(o.new_track_gate_px, "new_track_gate_px");
  positive(o.max_gate_px, "max_gate_px");
  positive(o.noise_floor_px, "noise_floor_px");
  positive(o.max_step_px, "max_step_px");
  auto at_least = [](int v, int lo, const char* name) {
    if (v < lo) throw Error(fmt::format("track option {}: expected >= {}, got {}", name, lo, v));
  };
  at_least(o.motion_window, 2, "motion_window");
  at_least(o.confirm_hits, 1, "confirm_hits");
  at_least(o.max_coast, 0, "max_coast");
  at_least(o.max_tentative_coast, 0, "max_tentative_coast");
  at_least(o.min_length, 1, "min_length");
  at_least(o.global_min_samples, 1, "global_min_samples");
}

TrackResult track_star_points(const std::vector<StarPoint>& input, const TrackOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  validate(opt);
  check_points(input);
  TrackResult result;
  TrackStats& st = result.stats;
  st.points_in = input.size();

  // Sort (stably) by frame, then check that time increases with frame.
  std::vector<std::size_t> order(input.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return input[a].frame < input[b].frame; });
  struct Frame {
    int frame;
    std::size_t begin, end;  // range in `order`
    double t_min, t_max, t_mid;
  };
  std::vector<Frame> frames;
  for (std::size_t k = 0; k < order.size();) {
    const int f = input[order[k]].frame;
    Frame fr{f, k, k, input[order[k]].time_s, input[order[k]].time_s, 0};
    std::size_t first_of_max = order[k];
    std::size_t first_of_min = order[k];
    while (k < order.size() && input[order[k]].frame == f) {
      const double t = input[order[k]].time_s;
      if (t < fr.t_min) {
        fr.t_min = t;
        first_of_min = order[k];
      }
      if (t > fr.t_max) {
        fr.t_max = t;
        first_of_max = order[k];
      }
      ++k;
    }
    fr.end = k;
    fr.t_mid = 0.5 * (fr.t_min + fr.t_max);
    if (!frames.empty() && !(fr.t_min > frames.back().t_max)) {
      throw Error(fmt::format(
          "star points: time must increase with frame, but point #{} of frame {} has time_s {} "
          "and point #{} of earlier frame {} has time_s {} (if frame times are unknown, write "
          "time_s = frame / frame rate)",
          first_of_min + 1, f, fr.t_min, first_of_max + 1, frames.back().frame,
          frames.back().t_max));
    }
    (void)first_of_max;
    frames.push_back(fr);
  }
  st.frames = frames.size();
  if (input.size() < static_cast<std::size_t>(opt.min_length)) {
    result.warnings.push_back(
        fmt::format("too few star points ({}) for a trajectory of min_length {}: no trajectories",
                    input.size(), opt.min_length));
    st.points_unassigned = input.size();
    st.elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return result;
  }

  std::vector<Track> tracks;
  std::vector<std::size_t> live;  // indices into tracks
  GlobalMotion global;            // fitted at the previous frame
  const int max_degree = opt.motion_model == MotionModel::kConstantAcceleration ? 2 : 1;

  std::vector<const StarPoint*> cur;
  std::vector<std::size_t> by_x;  // current points sorted by x
  std::vector<Prediction> pred;   // per live track
  std::vector<AssignmentEdge> edges;
  std::vector<char> taken;
  std::vector<Eigen::Vector2d> prev_pos, cur_pos;
  std::vector<MotionSample> samples;

  for (std::size_t fi = 0; fi < frames.size(); ++fi) {
    const Frame& fr = frames[fi];
    cur.clear();
    for (std::size_t k = fr.begin; k < fr.end; ++k) cur.push_back(&input[order[k]]);
    const std::size_t n_cur = cur.size();

    // Global motion prior for single-point tracks.
    bool have_global = false;
    GlobalMotion prior;
    if (opt.use_global_motion && fi > 0) {
      if (global.valid && global.samples >= opt.global_min_samples) {
        prior = global;
        have_global = true;
        ++st.global_fits;
      } else {
        const Frame& pf = frames[fi - 1];
        prev_pos.clear();
        cur_pos.clear();
        for (std::size_t k = pf.begin; k < pf.end; ++k)
          prev_pos.emplace_back(input[order[k]].x, input[order[k]].y);
        for (const StarPoint* p : cur) cur_pos.emplace_back(p->x, p->y);
        const int min_votes = std::max(
            3, static_cast<int>(0.3 * static_cast<double>(std::min(prev_pos.size(), n_cur))));
        if (auto d = vote_translation(prev_pos, cur_pos, opt.max_step_px, 2.0, min_votes)) {
          const double dt = fr.t_mid - pf.t_mid;
          prior.valid = true;
          prior.velocity = *d / dt;
          have_global = true;
          ++st.global_votes;
        }
      }
    }

    // Predict.
    pred.resize(live.size());
    for (std::size_t li = 0; li < live.size(); ++li) {
      const Track& tr = tracks[live[li]];
      const StarPoint& last = *tr.points.back();
      const int missed = fr.frame - last.frame - 1;
      const double t = fr.t_mid;
      Prediction& p = pred[li];
      if (tr.points.size() == 1) {
        p.position = {last.x, last.y};
        if (have_global) p.position += prior.velocity_at(p.position) * (t - last.time_s);
        p.radius = opt.new_track_gate_px;
      } else {
        const MotionPrediction m =
            predict_track_motion(tr.points, t, opt.motion_window, max_degree, opt.noise_floor_px);
        p.position = m.position;
        p.radius = std::max(opt.gate_px, opt.gate_sigmas * m.sigma_px);
      }
      p.radius = std::min(opt.max_gate_px, p.radius + opt.gate_growth_px * missed);
    }

    // Gate: candidate points of each track (points sorted by x for a range search).
    by_x.resize(n_cur);
    std::iota(by_x.begin(), by_x.end(), std::size_t{0});
    std::sort(by_x.begin(), by_x.end(), [&](std::size_t a, std::size_t b) {
      return cur[a]->x < cur[b]->x || (cur[a]->x == cur[b]->x && a < b);
    });
    taken.assign(n_cur, 0);
    std::vector<int> assigned_point(live.size(), -1);
    for (int pass = 0; pass < 2; ++pass) {
      const bool want_confirmed = pass == 0;
      std::vector<std::size_t> rows;  // indices into live
      for (std::size_t li = 0; li < live.size(); ++li)
        if (tracks[live[li]].confirmed == want_confirmed) rows.push_back(li);
      if (rows.empty()) continue;
      edges.clear();
      for (std::size_t r = 0; r < rows.size(); ++r) {
        const Prediction& p = pred[rows[r]];
        const double r2 = p.radius * p.radius;
        auto lo = std::lower_bound(by_x.begin(), by_x.end(), p.position.x() - p.radius,
                                   [&](std::size_t a, double v) { return cur[a]->x < v; });
        for (auto it = lo; it != by_x.end() && cur[*it]->x <= p.position.x() + p.radius; ++it) {
          if (taken[*it]) continue;
          const double dx = cur[*it]->x - p.position.x(), dy = cur[*it]->y - p.position.y();
          const double d2 = dx * dx + dy * dy;
          if (d2 <= r2) edges.push_back({static_cast<int>(r), static_cast<int>(*it), d2 / r2});
        }
      }
      const std::vector<int> m = solve_sparse_assignment(
          static_cast<int>(rows.size()), static_cast<int>(n_cur), edges, kPairLimit);
      for (std::size_t r = 0; r < rows.size(); ++r) {
        if (m[r] < 0) continue;
        assigned_point[rows[r]] = m[r];
        taken[m[r]] = 1;
      }
    }

    // Update tracks, collect steps of confirmed tracks for the global motion.
    samples.clear();
    std::vector<std::size_t> still_live;
    still_live.reserve(live.size() + n_cur);
    for (std::size_t li = 0; li < live.size(); ++li) {
      Track& tr = tracks[live[li]];
      if (assigned_point[li] >= 0) {
        const StarPoint* p = cur[assigned_point[li]];
        const StarPoint* prev = tr.points.back();
        tr.coasts += static_cast<std::size_t>(fr.frame - prev->frame - 1);
        if (tr.confirmed) {
          const double dt = p->time_s - prev->time_s;
          samples.push_back({Eigen::Vector2d(0.5 * (p->x + prev->x), 0.5 * (p->y + prev->y)),
                             Eigen::Vector2d(p->x - prev->x, p->y - prev->y) / dt});
        }
        tr.points.push_back(p);
        if (!tr.confirmed && static_cast<int>(tr.points.size()) >= opt.confirm_hits) {
          tr.confirmed = true;
          ++st.tracks_confirmed;
        }
        still_live.push_back(live[li]);
      } else {
        // Frames missed so far, counting this one.
        const int missed = fr.frame - tr.last_frame();
        const int allowed = tr.confirmed ? opt.max_coast : opt.max_tentative_coast;
        if (missed > allowed)
          tr.alive = false;
        else
          still_live.push_back(live[li]);
      }
    }
    for (std::size_t k = 0; k < n_cur; ++k) {
      if (taken[k]) continue;
      Track tr;
      tr.serial = tracks.size();
      tr.points.push_back(cur[k]);
      tr.confirmed = opt.confirm_hits <= 1;
      if (tr.confirmed) ++st.tracks_confirmed;
      ++st.tracks_started;
      still_live.push_back(tracks.size());
      tracks.push_back(std::move(tr));
    }
    live.swap(still_live);
    // Velocities in px/s; residuals below 0.5 px per frame step are never rejected.
    const double dt_frame = fi > 0 ? fr.t_mid - frames[fi - 1].t_mid : 1.0;
    global = fit_global_motion(samples, 0.5 / dt_frame);
  }

  // Output.
  std::vector<const Track*> out;
  for (const Track& tr : tracks) {
    if (!tr.confirmed) continue;
    if (static_cast<int>(tr.points.size()) < opt.min_length) {
      ++st.tracks_too_short;
      continue;
    }
    out.push_back(&tr);
  }
  std::stable_sort(out.begin(), out.end(), [](const Track* a, const Track* b) {
    return a->points.front()->frame < b->points.front()->frame;
  });
  result.trajectories.reserve(out.size());
  for (std::size_t k = 0; k < out.size(); ++k) {
    Trajectory traj;
    traj.id = static_cast<int>(k + 1);
    traj.points.reserve(out[k]->points.size());
    for (const StarPoint* p : out[k]->points) traj.points.push_back(*p);
    st.points_assigned += traj.points.size();
    st.coasts += out[k]->coasts;
    result.trajectories.push_back(std::move(traj));
  }
  st.trajectories = result.trajectories.size();
  st.points_unassigned = st.points_in - st.points_assigned;
  st.mean_length = st.trajectories > 0 ? static_cast<double>(st.points_assigned) /
                                             static_cast<double>(st.trajectories)
                                       : 0.0;
  if (st.trajectories == 0)
    result.warnings.push_back("no trajectory reached min_length; check --gate and the input");
  st.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return result;
}

}  // namespace startrail
