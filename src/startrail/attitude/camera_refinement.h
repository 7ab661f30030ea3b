#pragma once
// Joint refinement of the camera (focal length, principal point, radial distortion k1, k2,
// k3, tangential distortion p1, p2) and the attitude from identified stars, by robust
// weighted nonlinear least squares (Levenberg–Marquardt on the normal equations, Eigen only).
//
// Model: a matched star with catalog direction r (inertial) and measured centroid m (pixels,
// σ per axis) is predicted at p = camera.project_to_pixel(δq(δθ) ⊗ q · r): pinhole + the
// Brown–Conrady distortion of geometry/camera.h; free parameters δθ (3, sensor axes, rad)
// plus a chosen subset of {f, (cx, cy), k1, k2, k3, (p1, p2)}; the others stay at the
// camera's values. Cost Σ wᵢ |mᵢ − pᵢ|² / σᵢ² with Huber weights wᵢ (IRLS, threshold
// huber_k × the robust scale of the normalised residuals), so a misidentified star cannot
// drag the fit. No aspect (fx ≠ fy) or anisotropic-scale term: geometry/camera.h has one
// focal length (focal_length_mm / pixel_pitch_mm) shared by the simulator, the corrections
// and the camera JSON, and differential refraction is a compression along the vertical,
// which is at an arbitrary angle in the image, not along an image axis.
//
// Guards — free only what the data support:
//  1. counts and spread before fitting: the focal length needs min_stars_focal stars;
//     k1 min_stars_k1 (k2 min_stars_k2) of which min_outer_stars lie beyond
//     outer_radius_fraction of the corner radius (distortion is only seen at large radius),
//     k3 min_stars_k3 with min_outer_stars_k3 outer; the principal point min_stars_center
//     stars occupying min_occupied_cells of a 3 × 3 grid over the image; the tangential
//     pair min_stars_tangential with min_outer_stars outer in ≥ min_outer_quadrants_tangential
//     of the 4 quadrants around the principal point. k2 needs k1 and k3 needs k2;
//  2. after fitting, every freed parameter's σ (from the inverse normal matrix, scaled by
//     the fit's reduced χ²) must be small: the focal length's and distortion's as the pixel
//     displacement they cause at the image corner ≤ max_corner_sigma_px (for (p1, p2) the
//     largest 1-σ displacement over the corners and directions), the principal point's
//     ≤ max_center_sigma_px; and the scaled normal matrix must not be (numerically)
//     singular. Parameters beyond the focal length must also be significant: the principal
//     point's and (p1, p2)'s shift from the start (Mahalanobis, 2-D) and |k1|/σ, |k2|/σ,
//     |k3|/σ ≥ min_significance — a parameter the data cannot tell from its start value
//     adds noise and no accuracy. The checks run most fragile first (k3, k2, tangential,
//     principal point, k1, focal length); the first parameter that fails is dropped (with
//     those that need it) and the fit repeated — unless a more fragile freed parameter is
//     correlated with it by ≥ fragile_correlation, which is dropped instead (on the real
//     11.4° images the decentring pair and the principal point are correlated 0.96: with
//     both free σ(cx, cy) grows from 2 to 7.5 px). A degenerate fit drops the most fragile;
//  3. a physically sane result: focal length within ±max_focal_change, principal point
//     within max_center_shift_fraction of the image size, radial distortion monotonic and
//     below max_distortion_fraction at the corner, the tangential displacement at a corner
//     below max_distortion_fraction of its radius; otherwise the most fragile parameter is
//     dropped (the start camera is kept when nothing is left).
//
// Measured (camera_refinement_test.cc; STARTRAIL_REFINEMENT_SEEDS=200 for 200 seeds):
// a 60° lens with principal point (+14, −9) px, k1 −0.15, k2 0.05, k3 −0.03 (≈ 7 px at the
// corner), p1 6·10⁻⁴, p2 −4·10⁻⁴ (≈ 1 px at the corner), 300 stars at 0.1 px, all asked:
// all freed in 199 of 200 seeds, normalised errors (est − truth)/σ RMS p1 1.05, p2 1.00,
// k3 1.13 (20 seeds: 1.01, 1.37, 1.01); attitude error 33.4 ± 18.3″ (mean ± SD) vs
// 601 ± 33″ for focal+center+k1+k2 (the unmodelled decentring biases the principal point
// and the attitude), residual 0.141 px (= σ√2) vs 0.227 px. At 0.3 px, k3's σ is 1.1–1.8 px
// at the corner (k1, k2, k3 strongly correlated) and the guard keeps it fixed. Same lens
// without decentring and k3 = 0, all asked: tangential freed in 4 of 200 seeds, k3 in 1
// (a 3 σ test: ≈ 1 % and 0.3 % expected); attitude error 19.7 ± 11.6″ vs 18.6 ± 8.4″
// radial-only (40 seeds: none freed, identical 17.5 ± 9.3″). Refused: 15 stars (counts),
// stars on the left third (outer stars in 2 of 4 quadrants), stars in the central quarter,
// 25 stars at 1 px (σ(p1, p2) 1.5 px at the corner).
//
// Principal point vs attitude: for a narrow field a shift of the principal point by δ px is
// almost the same as a rotation by δ/f (they differ only by the perspective term, ∝ the
// field angle²), so their correlation is near ±1 and σ(cx, cy) is several pixels unless
// there are many stars over a wide field (20° field, 60–180 stars at 0.2 px: 1.5–3.5 px).
// Left fixed at a wrong value, though, the principal point biases the attitude by its whole
// offset (δ/f), while the stars still fit well; freed, the attitude is unbiased with the
// σ(cx, cy)/f the correlation implies. Hence the rule above: freed only when its offset is
// significant (≥ min_significance σ, so the bias removed exceeds the noise added) and
// σ ≤ max_center_sigma_px. The attitude σ reported here is the marginal one (the 3 × 3
// attitude block of the joint covariance, which includes the correlation); the pointing of
// the image centre pixel is determined equally well by both fits.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "startrail/geometry/camera.h"

namespace startrail {

// Which camera parameters to refine (the attitude is always estimated).
struct CameraParameters {
  bool focal = true;
  bool center = false;  // principal point cx, cy
  bool k1 = false;
  bool k2 = false;
  bool k3 = false;
  bool tangential = false;  // p1, p2 (one group)
  bool any() const { return focal || beyond_focal(); }
  bool beyond_focal() const { return center || k1 || k2 || k3 || tangential; }
  int count() const {
    return int(focal) + 2 * int(center) + int(k1) + int(k2) + int(k3) + 2 * int(tangential);
  }
  bool operator==(const CameraParameters&) const = default;
};
// "none" or '+'-joined names among focal, center, k1, k2, k3, tangential (e.g.
// "focal+center+k1"); k2 requires k1, k3 requires k2. Throws Error naming the bad token.
CameraParameters parse_camera_parameters(std::string_view text);
std::string to_string(const CameraParameters& p);  // "none", "focal", "focal+k1", …

struct CameraRefinementOptions {
  // Parameters requested (the guards may free fewer). Default: the focal length only.
  CameraParameters parameters;
  // Fewest matched stars to free each parameter.
  int min_stars_focal = 6;
  int min_stars_k1 = 12;
  int min_stars_k2 = 30;
  int min_stars_center = 20;
  int min_stars_k3 = 60;
  int min_stars_tangential = 20;
  // Distortion: at least min_outer_stars beyond this fraction of the corner radius.
  double outer_radius_fraction = 0.6;
  int min_outer_stars = 4;
  int min_outer_stars_k3 = 8;
  // Tangential distortion: the outer stars in at least this many of the 4 quadrants around
  // the principal point (its pattern changes sign across the image; stars on one side only
  // cannot tell it from a focal length / principal point change).
  int min_outer_quadrants_tangential = 3;
  // Principal point: stars in at least this many cells of a 3 × 3 grid over the image.
  int min_occupied_cells = 7;
  // Largest σ of a freed focal length or distortion coefficient, as its pixel displacement
  // at the image corner (px), and of a freed principal point (px).
  double max_corner_sigma_px = 1.0;
  double max_center_sigma_px = 5.0;
  // Principal point, k1, k2, k3, tangential: freed only when they differ from the start by
  // ≥ this many σ (Mahalanobis distance for the pairs (cx, cy) and (p1, p2)).
  double min_significance = 3.0;
  // When a parameter fails the checks above and a more fragile freed one (drop order) is
  // correlated with it by at least this much, the fragile one is dropped instead.
  double fragile_correlation = 0.9;
  // Sanity bounds of the result.
  double max_focal_change = 0.05;          // relative to the start focal length
  double max_center_shift_fraction = 0.2;  // of min(width, height), from the start point
  double max_distortion_fraction = 0.2;    // |radial − 1| at the image corner, and the
                                           // tangential displacement / radius there
  // Huber threshold in robust standard deviations of the normalised residuals.
  double huber_k = 3.0;
  int max_iterations = 50;  // Levenberg–Marquardt iterations per reweighting round
};

// One identified star.
struct CameraObservation {
  Eigen::Vector2d pixel;     // measured centroid, pixels (DESIGN.md convention)
  Eigen::Vector3d inertial;  // catalog unit vector (aberrated if so modelled)
  double sigma_px = 1.0;     // centroid σ per axis, pixels (> 0)
};

struct CameraRefinementSummary {
  bool valid = false;  // false: the start camera and attitude are returned unchanged
  CameraParameters requested, freed;
  std::vector<std::string> notes;  // why requested parameters were not freed
  CameraModel camera;              // refined camera (= start where not freed)
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // refined attitude, inertial → sensor
  // σ of the freed parameters (NaN where fixed); focal and centre in pixels.
  double sigma_focal_px = 0, sigma_cx_px = 0, sigma_cy_px = 0, sigma_k1 = 0, sigma_k2 = 0;
  double sigma_k3 = 0, sigma_p1 = 0, sigma_p2 = 0;
  // Marginal attitude covariance (rad², sensor axes) including the freed camera parameters.
  Eigen::Matrix3d attitude_covariance_rad2 = Eigen::Matrix3d::Zero();
  // Largest |correlation| between a principal-point coordinate and an attitude angle
  // (NaN when the principal point is fixed).
  double center_attitude_correlation = 0;
  // RMS of the pixel residuals (px, per star: √(mean |m − p|²)) of the focal-only fit
  // (attitude + focal length) and of the final fit, same stars.
  double rms_before_px = 0, rms_after_px = 0;
  double sigma_scale = 1;  // √(reduced χ²) that scales the σ above
  int stars = 0;           // observations used
  int downweighted = 0;    // observations with a Huber weight < 1 in the final fit
  int iterations = 0;      // total LM iterations
};

// Refines from the start camera and attitude (e.g. a focal-only fit). Never throws for
// degenerate data: returns valid = false with a note.
CameraRefinementSummary refine_camera(const std::vector<CameraObservation>& observations,
                                      const CameraModel& start, const Eigen::Quaterniond& q,
                                      const CameraRefinementOptions& options = {});

// Held-out check of a refinement (k-fold cross-validation): the stars are split at random
// into `folds` groups, `repeats` times (seeded: repeat r uses seed + r); the stars outside
// each group are refined from `start`, `q` with `options` (the guards see only them) and
// predict the pixels of the group's stars. A camera model that fits noise predicts held-out
// stars worse, one that captures the lens better. folds = 2: halves; folds = the number of
// stars: leave-one-out.
struct CameraHoldoutSummary {
  int repeats = 0, folds = 0;
  int fits = 0;         // valid fits (folds per repeat at most)
  int predictions = 0;  // held-out stars predicted
  // How often each parameter set was freed, most frequent first ("focal+center+k1", count).
  std::vector<std::pair<std::string, int>> freed;
  // RMS of the held-out residuals (px, per star: √(mean |m − p|²)) over all predictions, and
  // the SD over the repeats of each repeat's RMS. NaN without a valid fit.
  double rms_px = 0, rms_sd_px = 0;
};
CameraHoldoutSummary holdout_camera_refinement(const std::vector<CameraObservation>& observations,
                                               const CameraModel& start,
                                               const Eigen::Quaterniond& q,
                                               const CameraRefinementOptions& options = {},
                                               int repeats = 20, int folds = 2,
                                               std::uint64_t seed = 1);

// ∂distort/∂(u, v) at normalised (u, v), analytic (exposed for its test).
Eigen::Matrix2d distortion_jacobian(const CameraModel& camera, const Eigen::Vector2d& uv);

}  // namespace startrail
