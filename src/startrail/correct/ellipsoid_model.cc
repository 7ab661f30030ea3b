#include "startrail/correct/ellipsoid_model.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/random.h"

namespace startrail {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Indices of the sampled points: one uniformly drawn per time stratum (METHOD.md step 1).
std::vector<std::size_t> sample_indices(std::size_t n, int samples, std::uint64_t seed,
                                        std::uint64_t stream) {
  std::vector<std::size_t> idx;
  if (samples <= 0 || n <= static_cast<std::size_t>(samples)) {
    idx.resize(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    return idx;
  }
  const auto ns = static_cast<std::size_t>(samples);
  idx.reserve(ns);
  std::mt19937_64 rng = make_rng(seed, stream);
  for (std::size_t k = 0; k < ns; ++k) {
    const std::size_t lo = k * n / ns, hi = (k + 1) * n / ns;  // [lo, hi), hi > lo as n > ns
    std::uniform_int_distribution<std::size_t> pick(lo, hi - 1);
    idx.push_back(pick(rng));
  }
  return idx;
}

// Least squares dependent = q2 t² + q1 t + q0 in t' = (t − t0)/h, converted to pixel units.
// Returns false when the independent coordinate does not vary.
bool fit_direction(const std::vector<double>& t, const std::vector<double>& dep,
                   DirectionFit& out) {
  const std::size_t n = t.size();
  const auto [mn, mx] = std::minmax_element(t.begin(), t.end());
  const double tmin = *mn, tmax = *mx;
  out.span_px = tmax - tmin;
  const double h = 0.5 * (tmax - tmin);
  if (!(h > 1e-9)) return false;
  const double t0 = 0.5 * (tmax + tmin);
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const double s = (t[i] - t0) / h;
    const Eigen::Vector3d phi(s * s, s, 1.0);
    ata.noalias() += phi * phi.transpose();
    atb.noalias() += phi * dep[i];
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(ata, Eigen::EigenvaluesOnly);
  const double lmin = eig.eigenvalues()(0), lmax = eig.eigenvalues()(2);
  out.condition = lmin > 0 ? std::sqrt(lmax / lmin) : HUGE_VAL;
  if (!(out.condition < 1e8)) return false;
  const Eigen::Vector3d c = ata.ldlt().solve(atb);  // α, β, γ in t'
  double rss = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = (t[i] - t0) / h;
    const double r = dep[i] - ((c[0] * s + c[1]) * s + c[2]);
    rss += r * r;
  }
  out.rms_residual_px = std::sqrt(rss / static_cast<double>(n));
  out.q2 = c[0] / (h * h);
  out.q1 = c[1] / h - 2 * c[0] * t0 / (h * h);
  out.q0 = c[0] * t0 * t0 / (h * h) - c[1] * t0 / h + c[2];
  out.max_abs_slope =
      std::max(std::abs(2 * out.q2 * tmin + out.q1), std::abs(2 * out.q2 * tmax + out.q1));
  return true;
}

// φ(u, v) = (u², v², uv, u, v, 1), the design row of Eq. 2 in the image frame.
std::array<double, 6> design_row(double u, double v) { return {u * u, v * v, u * v, u, v, 1.0}; }

// Frame surface (u², v², uv, u, v, 1) -> paper form {k, m, n, p, q, l} in pixels.
std::array<double, 6> to_pixel_surface(const std::array<double, 6>& s, const ConicFrame& f) {
  const double sc = f.scale, cx = f.cx, cy = f.cy;
  const double k = s[0] / (sc * sc), m = s[1] / (sc * sc), n = s[2] / (sc * sc);
  const double p = s[3] / sc - 2 * k * cx - n * cy;
  const double q = s[4] / sc - 2 * m * cy - n * cx;
  const double l = s[5] - (k * cx * cx + m * cy * cy + n * cx * cy + p * cx + q * cy);
  return {k, m, n, p, q, l};
}

// Paper form {k, m, n, p, q, l} in pixels -> frame surface (u², v², uv, u, v, 1).
std::array<double, 6> to_frame_surface(const std::array<double, 6>& px, const ConicFrame& f) {
  const auto [k, m, n, p, q, l] = px;
  const double sc = f.scale, cx = f.cx, cy = f.cy;
  return {k * sc * sc,
          m * sc * sc,
          n * sc * sc,
          sc * (2 * k * cx + n * cy + p),
          sc * (2 * m * cy + n * cx + q),
          k * cx * cx + m * cy * cy + n * cx * cy + p * cx + q * cy + l};
}

std::string describe_refusals(const std::vector<TrajectoryFit>& fits) {
  std::string s;
  int shown = 0;
  for (const auto& f : fits) {
    if (f.usable()) continue;
    if (shown == 8) {
      s += "; ...";
      break;
    }
    s += fmt::format("{}trajectory {}: {}", shown ? "; " : "", f.trajectory, f.refusal);
    ++shown;
  }
  return s;
}

}  // namespace

TrajectoryFit fit_trajectory_points(std::span<const StarPoint> points, std::uint64_t stream,
                                    const EllipsoidFitOptions& options) {
  TrajectoryFit fit;
  fit.points_total = static_cast<int>(points.size());
  for (const StarPoint& p : points)
    if (!std::isfinite(p.x) || !std::isfinite(p.y))
      throw Error(
          fmt::format("frame {}: non-finite star point coordinate ({}, {})", p.frame, p.x, p.y));
  if (fit.points_total < std::max(options.min_points, 3)) {
    fit.refusal = fmt::format("too short: {} points (fewer than {})", fit.points_total,
                              std::max(options.min_points, 3));
    return fit;
  }
  const std::vector<std::size_t> idx =
      sample_indices(points.size(), options.samples, options.seed, stream);
  fit.points_sampled = static_cast<int>(idx.size());
  std::vector<double> xs, ys;
  xs.reserve(idx.size());
  ys.reserve(idx.size());
  for (std::size_t i : idx) {
    xs.push_back(points[i].x);
    ys.push_back(points[i].y);
  }
  // Repeated points: fewer than 3 distinct positions cannot define a parabola.
  {
    std::vector<std::pair<double, double>> distinct;
    for (std::size_t i = 0; i < xs.size() && distinct.size() < 3; ++i) {
      bool seen = false;
      for (const auto& d : distinct)
        if (std::abs(d.first - xs[i]) < 1e-9 && std::abs(d.second - ys[i]) < 1e-9) seen = true;
      if (!seen) distinct.emplace_back(xs[i], ys[i]);
    }
    if (distinct.size() < 3) {
      fit.refusal = fmt::format("repeated points: only {} distinct positions among {} samples",
                                distinct.size(), xs.size());
      return fit;
    }
  }
  const bool ok_x = fit_direction(ys, xs, fit.x_of_y);
  const bool ok_y = fit_direction(xs, ys, fit.y_of_x);
  if (!ok_x || !ok_y) {
    fit.refusal = fmt::format(
        "straight along {}: {} does not vary enough for the fit {} (span {:.3g} px, "
        "condition {:.3g})",
        ok_x ? "y" : "x", ok_x ? "x" : "y", ok_x ? "y(x)" : "x(y)",
        ok_x ? fit.y_of_x.span_px : fit.x_of_y.span_px,
        ok_x ? fit.y_of_x.condition : fit.x_of_y.condition);
    return fit;
  }
  const double ex = fit.x_of_y.rms_residual_px, ey = fit.y_of_x.rms_residual_px;
  fit.consistent =
      std::abs(ex - ey) <=
      std::max(options.consistency_floor_px, (options.consistency_ratio - 1) * std::min(ex, ey));
  // Representative point (step 3) among all given points.
  double best = HUGE_VAL;
  for (const StarPoint& p : points) {
    const double dx = p.x - fit.x_of_y(p.y), dy = p.y - fit.y_of_x(p.x);
    const double d = dx * dx + dy * dy;
    if (d < best) {
      best = d;
      fit.x_bar = p.x;
      fit.y_bar = p.y;
    }
  }
  if (fit.x_of_y.max_abs_slope > options.max_slope)
    fit.refusal = fmt::format(
        "nearly straight along x: the fit x(y) reaches |dx/dy| = {:.3g} (> {}), ill-conditioned",
        fit.x_of_y.max_abs_slope, options.max_slope);
  else if (fit.y_of_x.max_abs_slope > options.max_slope)
    fit.refusal = fmt::format(
        "nearly straight along y: the fit y(x) reaches |dy/dx| = {:.3g} (> {}), ill-conditioned",
        fit.y_of_x.max_abs_slope, options.max_slope);
  return fit;
}

std::string EllipsoidFitSummary::to_text() const {
  std::string s;
  s += fmt::format(
      "{:>6} {:>6} {:>6}  {:>12} {:>10} {:>10} {:>8} {:>8}  {:>12} {:>10} {:>10} "
      "{:>8} {:>8}  {:>5}  {:>9} {:>9}  {}\n",
      "traj", "points", "used", "a", "b", "c", "e_x", "cond_x", "a'", "b'", "c'", "e_y", "cond_y",
      "cons", "x_bar", "y_bar", "status");
  for (const auto& f : trajectories) {
    const bool fitted = f.x_of_y.condition > 0 && f.y_of_x.condition > 0;
    if (fitted)
      s += fmt::format(
          "{:>6} {:>6} {:>6}  {:>12.5g} {:>10.5g} {:>10.5g} {:>8.3f} {:>8.3g}  {:>12.5g} "
          "{:>10.5g} {:>10.5g} {:>8.3f} {:>8.3g}  {:>5}  {:>9.3f} {:>9.3f}  {}\n",
          f.trajectory, f.points_total, f.points_sampled, f.x_of_y.q2, f.x_of_y.q1, f.x_of_y.q0,
          f.x_of_y.rms_residual_px, f.x_of_y.condition, f.y_of_x.q2, f.y_of_x.q1, f.y_of_x.q0,
          f.y_of_x.rms_residual_px, f.y_of_x.condition, f.consistent ? "yes" : "no", f.x_bar,
          f.y_bar, f.usable() ? "used" : "refused: " + f.refusal);
    else
      s += fmt::format("{:>6} {:>6} {:>6}  refused: {}\n", f.trajectory, f.points_total,
                       f.points_sampled, f.refusal);
  }
  s += fmt::format("trajectories: {} used, {} refused\n", used, refused);
  s += "surface RMS residual:";
  for (int k = 0; k < 6; ++k)
    s += fmt::format(" {}={:.3g}", kCoefficientNames[static_cast<std::size_t>(k)],
                     surface_rms[static_cast<std::size_t>(k)]);
  s += fmt::format("\nnormal matrix condition: {:.3g}\nfit time: {:.3f} ms\n", condition,
                   elapsed_s * 1e3);
  return s;
}

std::string EllipsoidCorrectSummary::to_text() const {
  std::string s;
  s += fmt::format("points:            {}\n", points);
  s += fmt::format("corrected:         {}\n", corrected);
  s += fmt::format("no candidate:      {}\n", no_candidate);
  s += fmt::format("not fitted:        {} (trajectories or windows without κ_A)\n", not_fitted);
  s += fmt::format("trajectories:      {} ({} refused)\n", trajectories, trajectories_refused);
  for (const auto& f : refused) s += fmt::format("  trajectory {}: {}\n", f.trajectory, f.refusal);
  s += fmt::format("mean candidates:   {:.2f} per corrected point\n", mean_candidates);
  s += fmt::format("mean shift:        {:.4f} px\n", mean_shift_px);
  s += fmt::format("time:              {:.3f} ms\n", elapsed_s * 1e3);
  return s;
}

void EllipsoidModel::set_image(int width, int height) {
  if (width <= 0 || height <= 0)
    throw Error(
        fmt::format("ellipsoid model: image size must be positive, got {} x {}", width, height));
  width_ = width;
  height_ = height;
  frame_ = {0.5 * (width - 1), 0.5 * (height - 1), 0.5 * std::max(width, height)};
}

void EllipsoidModel::require_image_size(int width, int height) const {
  if (width != width_ || height != height_)
    throw Error(fmt::format("image size {} x {} does not match the model's {} x {}", width, height,
                            width_, height_));
}

void EllipsoidModel::check_points(const Trajectory& t) const {
  for (const StarPoint& p : t.points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y))
      throw Error(fmt::format("trajectory {}, frame {}: non-finite coordinate ({}, {})", t.id,
                              p.frame, p.x, p.y));
    if (p.x < -0.5 || p.y < -0.5 || p.x > width_ - 0.5 || p.y > height_ - 0.5)
      throw Error(fmt::format(
          "trajectory {}, frame {}: point ({:.3f}, {:.3f}) is outside the model's {} x {} image "
          "(tracks of another image size?)",
          t.id, p.frame, p.x, p.y, width_, height_));
  }
}

void EllipsoidModel::accumulate(const TrajectoryFit& fit) {
  const double u = (fit.x_bar - frame_.cx) / frame_.scale;
  const double v = (fit.y_bar - frame_.cy) / frame_.scale;
  const std::array<double, 6> phi = design_row(u, v);
  const TrajectoryCoefficients kappa = fit.coefficients();
  for (std::size_t i = 0; i < 6; ++i) {
    for (std::size_t j = 0; j < 6; ++j) ata_[i * 6 + j] += phi[i] * phi[j];
    for (std::size_t k = 0; k < 6; ++k) atb_[k][i] += phi[i] * kappa[k];
  }
  for (std::size_t k = 0; k < 6; ++k) btb_[k] += kappa[k] * kappa[k];
  ++trajectories_used_;
}

void EllipsoidModel::solve(EllipsoidFitSummary* summary) {
  if (trajectories_used_ < kMinTrajectories)
    throw Error(fmt::format(
        "ellipsoid model: needs at least {} usable trajectories (6 × 6 surface coefficients), "
        "got {}",
        kMinTrajectories, trajectories_used_));
  Eigen::Matrix<double, 6, 6> a;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) a(i, j) = ata_[static_cast<std::size_t>(i * 6 + j)];
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(a, Eigen::EigenvaluesOnly);
  const double lmin = eig.eigenvalues()(0), lmax = eig.eigenvalues()(5);
  const double condition = lmin > 0 ? lmax / lmin : HUGE_VAL;
  if (summary) summary->condition = condition;
  if (!(condition < 1e14))
    throw Error(fmt::format(
        "ellipsoid model: the {} representative points do not determine the quadratic surfaces "
        "(normal matrix condition {:.3g}; points on one line or conic?)",
        trajectories_used_, condition));
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(a);
  for (std::size_t k = 0; k < 6; ++k) {
    Eigen::Matrix<double, 6, 1> b;
    for (int i = 0; i < 6; ++i) b(i) = atb_[k][static_cast<std::size_t>(i)];
    const Eigen::Matrix<double, 6, 1> c = ldlt.solve(b);
    for (int i = 0; i < 6; ++i) frame_surfaces_[k][static_cast<std::size_t>(i)] = c(i);
  }
}

EllipsoidModel EllipsoidModel::fit(const std::vector<Trajectory>& trajectories,
                                   const EllipsoidFitOptions& options,
                                   EllipsoidFitSummary* summary) {
  if (options.samples < 3)
    throw Error(fmt::format("ellipsoid model: samples per trajectory must be >= 3, got {}",
                            options.samples));
  EllipsoidModel m;
  m.options_ = options;
  m.set_image(options.image_width, options.image_height);
  m.has_normal_equations_ = true;
  m.update(trajectories, summary);
  return m;
}

void EllipsoidModel::update(const std::vector<Trajectory>& trajectories,
                            EllipsoidFitSummary* summary) {
  if (!has_normal_equations_)
    throw Error(
        "ellipsoid model: built from published surfaces, it has no normal equations to "
        "update");
  const auto t0 = Clock::now();
  std::vector<TrajectoryFit> fits;
  fits.reserve(trajectories.size());
  for (const Trajectory& t : trajectories) {
    check_points(t);
    fits.push_back(fit_trajectory(t, options_));
  }
  EllipsoidModel next = *this;  // all or nothing: *this changes only on success
  int used = 0;
  for (const auto& f : fits)
    if (f.usable()) {
      next.accumulate(f);
      ++used;
    }
  if (next.trajectories_used_ < kMinTrajectories)
    throw Error(fmt::format(
        "ellipsoid model: needs at least {} usable trajectories, got {} of {} given{}{}",
        kMinTrajectories, next.trajectories_used_, trajectories.size(),
        used < static_cast<int>(fits.size()) ? " (refused: " : "",
        used < static_cast<int>(fits.size()) ? describe_refusals(fits) + ")" : ""));
  EllipsoidFitSummary s;
  next.solve(&s);
  *this = next;
  if (!summary) return;
  s.used = used;
  s.refused = static_cast<int>(fits.size()) - used;
  std::array<double, 6> rss{};
  for (const auto& f : fits) {
    if (!f.usable()) continue;
    const TrajectoryCoefficients pred = predict(f.x_bar, f.y_bar);
    const TrajectoryCoefficients k = f.coefficients();
    for (std::size_t i = 0; i < 6; ++i) rss[i] += (k[i] - pred[i]) * (k[i] - pred[i]);
  }
  for (std::size_t i = 0; i < 6; ++i) s.surface_rms[i] = used ? std::sqrt(rss[i] / used) : 0;
  s.trajectories = std::move(fits);
  s.elapsed_s = seconds_since(t0);
  *summary = std::move(s);
}

void EllipsoidModel::merge(const EllipsoidModel& other) {
  if (!has_normal_equations_ || !other.has_normal_equations_)
    throw Error("ellipsoid model: a model built from published surfaces cannot be merged");
  if (other.width_ != width_ || other.height_ != height_)
    throw Error(fmt::format("ellipsoid model: cannot merge a {} x {} model into a {} x {} one",
                            other.width_, other.height_, width_, height_));
  EllipsoidModel next = *this;
  for (std::size_t i = 0; i < 36; ++i) next.ata_[i] += other.ata_[i];
  for (std::size_t k = 0; k < 6; ++k) {
    for (std::size_t i = 0; i < 6; ++i) next.atb_[k][i] += other.atb_[k][i];
    next.btb_[k] += other.btb_[k];
  }
  next.trajectories_used_ += other.trajectories_used_;
  next.solve(nullptr);
  *this = next;
}

EllipsoidModel EllipsoidModel::from_surfaces(const std::array<std::array<double, 6>, 6>& surfaces,
                                             int image_width, int image_height) {
  EllipsoidModel m;
  m.options_.image_width = image_width;
  m.options_.image_height = image_height;
  m.set_image(image_width, image_height);
  for (std::size_t k = 0; k < 6; ++k) {
    for (double v : surfaces[k])
      if (!std::isfinite(v)) throw Error("ellipsoid model: non-finite surface coefficient");
    m.frame_surfaces_[k] = to_frame_surface(surfaces[k], m.frame_);
  }
  return m;
}

TrajectoryCoefficients EllipsoidModel::predict(double x, double y) const {
  const double u = (x - frame_.cx) / frame_.scale, v = (y - frame_.cy) / frame_.scale;
  const std::array<double, 6> phi = design_row(u, v);
  TrajectoryCoefficients out{};
  for (std::size_t k = 0; k < 6; ++k)
    for (std::size_t i = 0; i < 6; ++i) out[k] += frame_surfaces_[k][i] * phi[i];
  return out;
}

std::array<double, 6> EllipsoidModel::surface(int kappa) const {
  if (kappa < 0 || kappa > 5) throw Error(fmt::format("ellipsoid model: no coefficient {}", kappa));
  return to_pixel_surface(frame_surfaces_[static_cast<std::size_t>(kappa)], frame_);
}

PointCorrection EllipsoidModel::correct_point(double x, double y,
                                              const TrajectoryCoefficients& kappa_a,
                                              double epsilon_px) const {
  // Level sets f_κ(u, v) = κ_A in the frame: (u², v², uv, u, v, 1) -> A u² + B uv + C v² + ...
  std::array<Conic, 6> level;
  for (std::size_t k = 0; k < 6; ++k) {
    const auto& s = frame_surfaces_[k];
    level[k] = Conic{s[0], s[2], s[1], s[3], s[4], s[5] - kappa_a[k]};
  }
  PointCorrection r;
  // The candidate window |x − x_A| <= ε, |y − y_A| <= ε in the frame.
  const ConicBox box{
      (x - epsilon_px - frame_.cx) / frame_.scale, (x + epsilon_px - frame_.cx) / frame_.scale,
      (y - epsilon_px - frame_.cy) / frame_.scale, (y + epsilon_px - frame_.cy) / frame_.scale};
  // A level set that cannot enter the window contributes no candidate to any of its five
  // pairs (an exact test, see Conic::may_cross): those pairs are skipped.
  std::array<bool, 6> crosses{};
  for (std::size_t k = 0; k < 6; ++k) crosses[k] = level[k].may_cross(box);
  std::array<PreparedConic, 6> prepared;
  for (std::size_t k = 0; k < 6; ++k)
    if (crosses[k]) prepared[k] = prepare_conic(level[k]);
  double sx = 0, sy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < 6; ++i)
    for (std::size_t j = i + 1; j < 6; ++j) {
      if (!crosses[i] || !crosses[j]) continue;
      const ConicIntersection hit =
          intersect_prepared(prepared[i], prepared[j], ConicFrame{}, &box);
      if (hit.infinite) {
        ++r.infinite_pairs;
        continue;
      }
      r.intersections += hit.count + hit.outside_box;
      for (int h = 0; h < hit.count; ++h) {
        const Vec2& p = hit.points[static_cast<std::size_t>(h)];
        const double px = frame_.cx + frame_.scale * p.x, py = frame_.cy + frame_.scale * p.y;
        if (std::abs(px - x) <= epsilon_px && std::abs(py - y) <= epsilon_px) {
          ++r.candidates;
          sx += px;
          sy += py;
          sxx += px * px;
          syy += py * py;
        }
      }
    }
  if (r.candidates == 0) {
    r.x = x;
    r.y = y;
    r.status = CorrectionStatus::kNoCandidate;
    return r;
  }
  const double n = r.candidates;
  r.x = sx / n;
  r.y = sy / n;
  r.status = CorrectionStatus::kCorrected;
  if (r.candidates >= 2) {
    const double vx = std::max(0.0, (sxx - n * r.x * r.x) / (n - 1));
    const double vy = std::max(0.0, (syy - n * r.y * r.y) / (n - 1));
    r.sigma = std::sqrt(0.5 * (vx + vy) / n);
  }
  return r;
}

EllipsoidCorrection EllipsoidModel::correct(const std::vector<Trajectory>& tracks,
                                            const EllipsoidCorrectOptions& options) const {
  const auto t0 = Clock::now();
  if (!(options.epsilon_px > 0) || !std::isfinite(options.epsilon_px))
    throw Error(
        fmt::format("ellipsoid correction: epsilon must be a positive number of pixels, "
                    "got {}",
                    options.epsilon_px));
  if (options.window < 0 || (options.window > 0 && options.window < options_.min_points))
    throw Error(fmt::format(
        "ellipsoid correction: window must be 0 (whole trajectory) or >= {} points, got {}",
        options_.min_points, options.window));
  for (const Trajectory& t : tracks) check_points(t);
  EllipsoidCorrection out;
  EllipsoidCorrectSummary& s = out.summary;
  double candidates = 0, shift = 0;
  auto emit = [&](const Trajectory& t, const StarPoint& p, const PointCorrection* c) {
    CorrectedPoint cp;
    cp.trajectory = t.id;
    cp.point = p;
    cp.x_corr = p.x;
    cp.y_corr = p.y;
    cp.status = CorrectionStatus::kNotFitted;
    if (c) {
      cp.x_corr = c->x;
      cp.y_corr = c->y;
      cp.sigma_corr = c->sigma;
      cp.status = c->status;
    }
    ++s.points;
    switch (cp.status) {
      case CorrectionStatus::kCorrected:
        ++s.corrected;
        candidates += c->candidates;
        shift += std::hypot(cp.x_corr - p.x, cp.y_corr - p.y);
        break;
      case CorrectionStatus::kNoCandidate:
        ++s.no_candidate;
        break;
      default:
        ++s.not_fitted;
        break;
    }
    out.points.push_back(cp);
  };
  for (const Trajectory& t : tracks) {
    ++s.trajectories;
    const TrajectoryFit whole = fit_trajectory(t, options_);
    if (!whole.usable()) {
      ++s.trajectories_refused;
      s.refused.push_back(whole);
    }
    const std::size_t n = t.points.size();
    for (std::size_t i = 0; i < n; ++i) {
      const StarPoint& p = t.points[i];
      TrajectoryFit local;
      const TrajectoryFit* fit = &whole;
      if (options.window > 0 && n > static_cast<std::size_t>(options.window)) {
        const auto w = static_cast<std::size_t>(options.window);
        const std::size_t lo = std::min(i >= w / 2 ? i - w / 2 : 0, n - w);
        local = fit_trajectory_points(std::span<const StarPoint>(t.points).subspan(lo, w),
                                      static_cast<std::uint64_t>(t.id), options_);
        fit = &local;
      }
      if (!fit->usable()) {
        emit(t, p, nullptr);
        continue;
      }
      const PointCorrection c = correct_point(p.x, p.y, fit->coefficients(), options.epsilon_px);
      emit(t, p, &c);
    }
  }
  if (s.corrected) {
    s.mean_candidates = candidates / s.corrected;
    s.mean_shift_px = shift / s.corrected;
  }
  s.elapsed_s = seconds_since(t0);
  return out;
}

nlohmann::json EllipsoidModel::to_json() const {
  using nlohmann::json;
  json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["image"] = {{"width", width_}, {"height", height_}};
  j["fit_options"] = {{"samples", options_.samples},
                      {"seed", options_.seed},
                      {"min_points", options_.min_points},
                      {"consistency_ratio", options_.consistency_ratio},
                      {"consistency_floor_px", options_.consistency_floor_px},
                      {"max_slope", options_.max_slope}};
  j["trajectories_used"] = trajectories_used_;
  j["frame"] = {{"cx", frame_.cx}, {"cy", frame_.cy}, {"scale", frame_.scale}};
  // The paper's form (Eq. 2, pixel units), for reading; the frame surfaces are authoritative.
  json px = json::object();
  for (int k = 0; k < 6; ++k) {
    const auto s = surface(k);
    px[kCoefficientNames[static_cast<std::size_t>(k)]] = {{"k", s[0]}, {"m", s[1]}, {"n", s[2]},
                                                          {"p", s[3]}, {"q", s[4]}, {"l", s[5]}};
  }
  j["surfaces_px"] = px;
  j["frame_surfaces"] = frame_surfaces_;
  if (has_normal_equations_)
    j["normal_equations"] = {{"ata", ata_}, {"atb", atb_}, {"btb", btb_}};
  else
    j["normal_equations"] = nullptr;
  return j;
}

EllipsoidModel EllipsoidModel::from_json(const nlohmann::json& j, const std::string& source) {
  auto fail = [&](const std::string& what) { return Error(fmt::format("{}: {}", source, what)); };
  if (!j.is_object()) throw fail("not a JSON object");
  if (!j.contains("format") || !j["format"].is_string())
    throw fail("no 'format' (expected \"startrail-ellipsoid-model\")");
  if (j["format"].get<std::string>() != kFormat)
    throw fail(
        fmt::format("format is \"{}\", expected \"{}\"", j["format"].get<std::string>(), kFormat));
  if (!j.contains("version") || !j["version"].is_number_integer())
    throw fail("no integer 'version'");
  if (j["version"].get<long long>() != kVersion)
    throw fail(fmt::format("version {} is not supported (this build reads version {})",
                           j["version"].get<long long>(), kVersion));
  auto number = [&](const nlohmann::json& obj, const char* key, const std::string& where) {
    if (!obj.is_object() || !obj.contains(key) || !obj[key].is_number())
      throw fail(fmt::format("missing or non-numeric '{}{}'", where, key));
    const double v = obj[key].get<double>();
    if (!std::isfinite(v)) throw fail(fmt::format("'{}{}' is not finite", where, key));
    return v;
  };
  auto integer = [&](const nlohmann::json& obj, const char* key, const std::string& where) {
    if (!obj.is_object() || !obj.contains(key) || !obj[key].is_number_integer())
      throw fail(fmt::format("missing or non-integer '{}{}'", where, key));
    return obj[key].get<long long>();
  };
  EllipsoidModel m;
  if (!j.contains("image")) throw fail("missing 'image'");
  const long long w = integer(j["image"], "width", "image.");
  const long long h = integer(j["image"], "height", "image.");
  if (w <= 0 || h <= 0 || w > 1000000 || h > 1000000)
    throw fail(fmt::format("image size {} x {} is not valid", w, h));
  m.set_image(static_cast<int>(w), static_cast<int>(h));
  if (j.contains("fit_options")) {
    const auto& o = j["fit_options"];
    m.options_.samples = static_cast<int>(integer(o, "samples", "fit_options."));
    if (!o.contains("seed") || !o["seed"].is_number_unsigned())
      throw fail("missing or non-integer 'fit_options.seed'");
    m.options_.seed = o["seed"].get<std::uint64_t>();
    m.options_.min_points = static_cast<int>(integer(o, "min_points", "fit_options."));
    m.options_.consistency_ratio = number(o, "consistency_ratio", "fit_options.");
    m.options_.consistency_floor_px = number(o, "consistency_floor_px", "fit_options.");
    m.options_.max_slope = number(o, "max_slope", "fit_options.");
  }
  m.options_.image_width = m.width_;
  m.options_.image_height = m.height_;
  const long long used = integer(j, "trajectories_used", "");
  if (used < 0) throw fail("'trajectories_used' is negative");
  m.trajectories_used_ = static_cast<int>(used);
  auto numbers = [&](const nlohmann::json& a, std::size_t n, const std::string& what) {
    if (!a.is_array() || a.size() != n)
      throw fail(fmt::format("'{}' must be an array of {} numbers", what, n));
    std::vector<double> v;
    for (const auto& e : a) {
      if (!e.is_number() || !std::isfinite(e.get<double>()))
        throw fail(fmt::format("'{}' holds a non-numeric or non-finite value", what));
      v.push_back(e.get<double>());
    }
    return v;
  };
  if (!j.contains("frame_surfaces") || !j["frame_surfaces"].is_array() ||
      j["frame_surfaces"].size() != 6)
    throw fail("'frame_surfaces' must be 6 arrays of 6 numbers");
  for (std::size_t k = 0; k < 6; ++k) {
    const auto v = numbers(j["frame_surfaces"][k], 6, "frame_surfaces");
    std::copy(v.begin(), v.end(), m.frame_surfaces_[k].begin());
  }
  if (j.contains("normal_equations") && !j["normal_equations"].is_null()) {
    const auto& ne = j["normal_equations"];
    if (!ne.is_object() || !ne.contains("ata") || !ne.contains("atb") || !ne.contains("btb"))
      throw fail("'normal_equations' must hold 'ata', 'atb' and 'btb'");
    const auto ata = numbers(ne["ata"], 36, "normal_equations.ata");
    std::copy(ata.begin(), ata.end(), m.ata_.begin());
    if (!ne["atb"].is_array() || ne["atb"].size() != 6)
      throw fail("'normal_equations.atb' must be 6 arrays of 6 numbers");
    for (std::size_t k = 0; k < 6; ++k) {
      const auto v = numbers(ne["atb"][k], 6, "normal_equations.atb");
      std::copy(v.begin(), v.end(), m.atb_[k].begin());
    }
    const auto btb = numbers(ne["btb"], 6, "normal_equations.btb");
    std::copy(btb.begin(), btb.end(), m.btb_.begin());
    m.has_normal_equations_ = true;
    if (m.trajectories_used_ < kMinTrajectories)
      throw fail(fmt::format("'trajectories_used' is {}, fewer than {}", m.trajectories_used_,
                             kMinTrajectories));
  }
  return m;
}

void EllipsoidModel::save(const std::filesystem::path& path) const {
  AtomicFile out(path);
  out.stream() << to_json().dump(2) << "\n";
  out.commit();
}

EllipsoidModel EllipsoidModel::load(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(fmt::format("{}: cannot open model file", path.string()));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", path.string(), e.what()));
  }
  return from_json(j, path.string());
}

}  // namespace startrail
