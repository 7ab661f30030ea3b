#pragma once
// The ellipsoid model of Sensors 2018, 18, 4259 (../shared/paper), read as fixed in
// ../shared/docs/METHOD.md. Steps:
//   1. sampling: N points per trajectory, one per time stratum (seeded);
//   2. bidirectional fit (Eq. 1): x = a y² + b y + c and y = a' x² + b' x + c', least
//      squares in centred/scaled coordinates, coefficients stored in pixel units (as the
//      paper's Appendix A1–A52 print them), residuals e_x, e_y and the consistency check;
//   3. representative point (x̄, ȳ): the trajectory point minimising
//      |x − x̂(y)|² + |y − ŷ(x)|²;
//   4. the ellipsoid model (Eq. 2): each κ ∈ {a, b, c, a', b', c'} as a quadratic surface
//      κ ≈ k x̄² + m ȳ² + n x̄ȳ + p x̄ + q ȳ + l, least squares over J ≥ 6 trajectories.
//      The normal equations are kept (in the image frame u = (x − cx)/s, s = half the larger
//      image side), so update() and merge() equal one fit over all trajectories;
//   5. correction: for a point A with trajectory coefficients κ_A, the six level sets
//      f_κ(x, y) = κ_A are conics; their 15 pairwise intersections (intersect_conics, exact)
//      within ε of A (|Δx| ≤ ε and |Δy| ≤ ε) are the candidates, the corrected point is
//      their mean; no candidate: A is kept with status no_candidate;
//   6. transfer: a model fitted on one data set corrects another (the tracks supply κ_A).
//
// κ_A of a point: EllipsoidCorrectOptions::window. 0 (default, the paper's Table 1):
// κ_A is the whole trajectory's fit (steps 1–2), so every point of a trajectory has the same
// level sets, which meet near the trajectory's representative point: only points within ε
// of that meeting point get a candidate (one corrected point per trajectory, as Table 1).
// w > 0 (Tables 3–4, consecutive points of one trajectory): κ_A is fitted on the w points
// of A's trajectory centred on A (shifted inward at the ends), so each point gets its own
// level sets meeting near it.
#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "startrail/core/star_point.h"
#include "startrail/correct/conic.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/track/trajectory.h"

namespace startrail {

// The six coefficients κ of Eq. 1 in pixel units, in the paper's order a, b, c, a', b', c'.
// x = a y² + b y + c; y = a' x² + b' x + c'.
using TrajectoryCoefficients = std::array<double, 6>;
inline constexpr std::array<const char*, 6> kCoefficientNames{"a", "b", "c", "a'", "b'", "c'"};

// One direction of the bidirectional fit: dependent = q2 t² + q1 t + q0 (pixel units).
struct DirectionFit {
  double q2 = 0, q1 = 0, q0 = 0;
  double rms_residual_px = 0;  // RMS of dependent − fit over the sampled points
  // Condition number (2-norm) of the least-squares design [t², t, 1] in the centred/scaled
  // coordinate t' = (t − mean)/half-range; large when the samples crowd at few abscissae.
  double condition = 0;
  double span_px = 0;        // range of the independent coordinate over the samples
  double max_abs_slope = 0;  // max |d dependent / d t| of the fit over the samples
  double operator()(double t) const { return (q2 * t + q1) * t + q0; }
};

struct EllipsoidFitOptions {
  // Points sampled per trajectory (METHOD.md step 1). Paper: 100 in simulation, 120 on real
  // data. A trajectory with fewer points uses all of them.
  int samples = 100;
  std::uint64_t seed = 1;  // sampling RNG; stream = trajectory id
  // Shortest usable trajectory (or window), points. A parabola has 3 parameters; 10 leaves
  // residual degrees of freedom for the residuals to mean something.
  int min_points = 10;
  // Consistency check of step 2: e_x and e_y are "consistent" when
  // |e_x − e_y| <= max(consistency_floor_px, (consistency_ratio − 1) · min(e_x, e_y)),
  // i.e. within a factor 1.5 of each other, or both below 0.1 px apart (noise-free data).
  // The paper calls for the second-level fit when they disagree; that fit (step 4) is done
  // in every case, so the check is a report, not a branch.
  double consistency_ratio = 1.5;
  double consistency_floor_px = 0.1;
  // A direction whose fit has |slope| above this anywhere on the samples (the trajectory is
  // within atan(1/10) ≈ 5.7° of parallel to that direction's independent axis, so x(y) or
  // y(x) is nearly vertical) is ill-conditioned: the trajectory is refused from the model
  // (and gets no κ_A when correcting), with the reason in its TrajectoryFit.
  double max_slope = 10;
  // Image size, px. The model's frame (centre, scale) is fixed by it, so fits of the same
  // sensor merge exactly; points outside [-0.5, W - 0.5] × [-0.5, H - 0.5] are bad input.
  int image_width = 1024;
  int image_height = 1024;
};

// Steps 1–3 for one trajectory (or one window of it).
struct TrajectoryFit {
  int trajectory = 0;           // id
  int points_total = 0;         // points given
  int points_sampled = 0;       // points used by the fits (min(samples, points_total))
  DirectionFit x_of_y;          // x = a y² + b y + c, residual e_x along x
  DirectionFit y_of_x;          // y = a' x² + b' x + c', residual e_y along y
  bool consistent = false;      // e_x ≈ e_y (EllipsoidFitOptions::consistency_*)
  double x_bar = 0, y_bar = 0;  // representative point, px (step 3)
  // Empty when the trajectory is usable; else why not (too short, repeated points, nearly
  // straight along an axis, ...). Refused trajectories are left out of the model and their
  // points are not corrected (status not_fitted).
  std::string refusal;

  bool usable() const { return refusal.empty(); }
  TrajectoryCoefficients coefficients() const {
    return {x_of_y.q2, x_of_y.q1, x_of_y.q0, y_of_x.q2, y_of_x.q1, y_of_x.q0};
  }
};

// Steps 1–3 on `points` (time order). `stream` selects the sampling RNG stream (the
// trajectory id). Throws Error for non-finite coordinates; degenerate input is reported in
// TrajectoryFit::refusal, not thrown.
TrajectoryFit fit_trajectory_points(std::span<const StarPoint> points, std::uint64_t stream,
                                    const EllipsoidFitOptions& options);
inline TrajectoryFit fit_trajectory(const Trajectory& t, const EllipsoidFitOptions& options) {
  TrajectoryFit f = fit_trajectory_points(t.points, static_cast<std::uint64_t>(t.id), options);
  f.trajectory = t.id;
  return f;
}

struct EllipsoidFitSummary {
  std::vector<TrajectoryFit> trajectories;  // every trajectory given, in input order
  int used = 0, refused = 0;
  // Per coefficient κ (order a, b, c, a', b', c'): RMS of κ_j − f_κ(x̄_j, ȳ_j) over the used
  // trajectories of this fit (0 when J = 6: the surface interpolates).
  std::array<double, 6> surface_rms{};
  // Condition number (2-norm) of the 6 × 6 normal matrix in the image frame.
  double condition = 0;
  double elapsed_s = 0;
  // Human-readable per-trajectory table and totals (what `startrail fit` prints).
  std::string to_text() const;
};

struct EllipsoidCorrectOptions {
  // Candidate window of step 5, px: |x − x_A| <= ε and |y − y_A| <= ε. Paper: 2 px in
  // simulation, 15 px on real data.
  double epsilon_px = 2.0;
  // κ_A from the whole trajectory (0, the default, the paper's Table 1) or from a window of
  // this many points of the trajectory centred on A (>= min_points; see the file comment).
  int window = 0;
};

// Step 5 for one point.
struct PointCorrection {
  double x = 0, y = 0;  // corrected position (A itself when no candidate)
  // 1-σ per axis of the mean of the kept candidates (their spread / sqrt(n)), px; 0 with
  // fewer than 2 candidates.
  double sigma = 0;
  int candidates = 0;  // kept intersections (within ε)
  // Real intersections of the 15 pairs seen: the candidates plus those found outside the
  // ε-window (a lower bound: pairs and lines that cannot reach the window are not solved).
  int intersections = 0;
  int infinite_pairs = 0;  // pairs whose level sets coincide (skipped)
  CorrectionStatus status = CorrectionStatus::kNoCandidate;
};

struct EllipsoidCorrectSummary {
  int points = 0, corrected = 0, no_candidate = 0, not_fitted = 0;
  int trajectories = 0, trajectories_refused = 0;
  std::vector<TrajectoryFit> refused;  // the trajectories without κ_A, and why
  double mean_candidates = 0;          // over corrected points
  double mean_shift_px = 0;            // mean |corrected − measured| over corrected points
  double elapsed_s = 0;
  std::string to_text() const;
};

struct EllipsoidCorrection {
  std::vector<CorrectedPoint> points;  // every input point, in input order
  EllipsoidCorrectSummary summary;
};

class EllipsoidModel {
 public:
  static constexpr int kMinTrajectories = 6;  // 6 × 6 coefficients: J = 6 interpolates
  static constexpr const char* kFormat = "startrail-ellipsoid-model";
  static constexpr int kVersion = 1;

  // Steps 1–4. Throws Error when fewer than 6 trajectories are usable (naming the refused
  // ones), when the representative points do not determine the surfaces (e.g. collinear),
  // or for bad input (NaN, points outside the image). `summary` receives the report.
  static EllipsoidModel fit(const std::vector<Trajectory>& trajectories,
                            const EllipsoidFitOptions& options = {},
                            EllipsoidFitSummary* summary = nullptr);
  // A model from published surface coefficients, pixel units: surfaces[κ] = {k, m, n, p, q, l}
  // of Eq. 2 for κ = a, b, c, a', b', c' (e.g. the paper's A53–A54). It corrects but holds no
  // normal equations: update() and merge() throw.
  static EllipsoidModel from_surfaces(const std::array<std::array<double, 6>, 6>& surfaces,
                                      int image_width, int image_height);

  // Adds trajectories (steps 1–3 with this model's fit options) to the normal equations and
  // re-solves: the same model as one fit over all trajectories seen.
  void update(const std::vector<Trajectory>& trajectories, EllipsoidFitSummary* summary = nullptr);
  // Adds another fit's normal equations (same image size, else Error; this model's fit
  // options are kept: merge fits made with the same options to get one fit's result).
  void merge(const EllipsoidModel& other);

  // f_κ(x, y) for the six κ, pixel units.
  TrajectoryCoefficients predict(double x, double y) const;
  // Surface of coefficient `kappa` (0..5 = a..c') in the paper's form {k, m, n, p, q, l},
  // pixel units (Eq. 2).
  std::array<double, 6> surface(int kappa) const;

  // Step 5 for the point (x, y) with trajectory coefficients `kappa_a`.
  PointCorrection correct_point(double x, double y, const TrajectoryCoefficients& kappa_a,
                                double epsilon_px) const;
  // Steps 5–6 for every point of `tracks` (κ_A per EllipsoidCorrectOptions::window, with this
  // model's fit options). Throws Error for NaN or points outside the model's image.
  EllipsoidCorrection correct(const std::vector<Trajectory>& tracks,
                              const EllipsoidCorrectOptions& options = {}) const;

  // Versioned JSON: {"format": "startrail-ellipsoid-model", "version": 1, "image", ...}.
  nlohmann::json to_json() const;
  // Throws Error naming `source` for another format or version, missing or non-finite
  // fields, or inconsistent sizes.
  static EllipsoidModel from_json(const nlohmann::json& j, const std::string& source = "model");
  void save(const std::filesystem::path& path) const;  // atomic
  static EllipsoidModel load(const std::filesystem::path& path);
  // Throws Error unless the model was fitted for a width × height image.
  void require_image_size(int width, int height) const;

  int image_width() const { return width_; }
  int image_height() const { return height_; }
  int trajectories_used() const { return trajectories_used_; }
  bool has_normal_equations() const { return has_normal_equations_; }
  const EllipsoidFitOptions& fit_options() const { return options_; }
  // Image frame of the surfaces: u = (x − cx)/s, v = (y − cy)/s.
  const ConicFrame& frame() const { return frame_; }

 private:
  void accumulate(const TrajectoryFit& fit);
  void check_points(const Trajectory& t) const;
  void solve(EllipsoidFitSummary* summary);
  void set_image(int width, int height);

  EllipsoidFitOptions options_;
  int width_ = 0, height_ = 0;
  ConicFrame frame_;
  // Normal equations in the frame: ata_ = Σ φφᵀ, atb_[κ] = Σ φ κ_j, btb_[κ] = Σ κ_j²,
  // φ = (u², v², uv, u, v, 1).
  std::array<double, 36> ata_{};
  std::array<std::array<double, 6>, 6> atb_{};
  std::array<double, 6> btb_{};
  int trajectories_used_ = 0;
  bool has_normal_equations_ = false;
  // Solved surfaces in the frame, order (u², v², uv, u, v, 1) per κ.
  std::array<std::array<double, 6>, 6> frame_surfaces_{};
};

}  // namespace startrail
