#pragma once
// Star identification and attitude for one frame of star points: lost-in-space (4-star
// pattern hash, pattern_database.h) or tracking (a predicted attitude), then a verification
// that bounds the chance of a false match, identification of every other star, and a
// weighted QUEST attitude with its covariance (estimation.h).
//
// Lost in space:
//  1. points sorted by flux (brightest first; points flagged blended, edge or rough
//     background after all others), thinned like the database's pattern stars
//     (no two within the level's separation), the first `pattern_checking_stars` used;
//  2. their 4-subsets in breadth-first order (all of stars 0..3, then those with star 4, …)
//     are looked up by their edge ratios (±ratio_tolerance of the database);
//  3. each catalog candidate: the best of the 24 star correspondences must agree edge by
//     edge within the tolerance, and its scale give a focal length within ±fov_tolerance of
//     the camera's; its 4 stars give an attitude (QUEST) and a focal length;
//  4. verification: the catalog stars inside the image at that attitude (brightest first,
//     at most 2n + 10 of them) are projected; every other image point (n − 4 trials) counts
//     as a success when a projected star lies within match_radius_px. Under the null
//     hypothesis (a wrong attitude) a point hits a projected star by chance with
//     p = K·π r² / (W·H), K the projected stars inside the image (their measured density),
//     so P(≥ m successes) is the binomial tail. The k-th candidate tested in a frame is
//     accepted when k · P ≤ false_match_threshold (Bonferroni over the candidates actually
//     tested): the probability that a frame is given a false attitude is then
//     ≤ false_match_threshold, whatever the number of candidates.
//  5. refinement: all points matched to all projected stars (nearest, one-to-one), attitude
//     re-estimated with the weights, focal length refined jointly with it by weighted least
//     squares (focal_attitude.h; the covariance is then marginal over the focal length),
//     twice, with the match radius narrowed to max(final_radius_px, 5 × the RMS residual);
//  6. optional (camera_refinement.parameters beyond the focal length): the camera's focal
//     length, principal point and radial distortion refined jointly with the attitude
//     (camera_refinement.h, which frees only what the matched stars support), the catalog
//     re-matched with the refined camera, the attitude re-estimated (QUEST) — kept only if
//     it passes the same residual check, loses no more than max(2, 10 %) of the matches and
//     moves the image centre's direction by less than the verification radius; otherwise
//     the focal-only answer of step 5 stands (a note says why). When step 5's answer fails
//     its residual check (a distorted lens: the identification verified, the focal-only
//     fit's residuals far above the centroid noise), step 6 is still tried, and its answer,
//     checked the same way, is the only one;
//  7. screening (match_screening.h), in every fit of steps 5 and 6: matched stars left out of
//     the attitude (they stay identified — the verification counted them — but do not pull
//     the estimate): (a) those with another database star within the unresolved radius (one
//     point at the pair's photocentre), (b) points with an excluded flag (blended: one
//     component with two maxima), both unless fewer than min_matches stars would remain;
//     (c) after the last pass, > reject_sigma outliers, the worst first, refitted after each,
//     never below min_matches. The counts are in FrameSolution::dropped_*.
// Tracking: the catalog projected at the predicted attitude, points matched within
// track_radius_px, verified the same way (one hypothesis, all matches are evidence), refined.
//
// Parity (SolveOptions::parity): the pattern ratios are mirror-invariant, the attitude fit
// and the verification are not, so a left-right mirrored image (FITS stored bottom row first
// and shown top-down — a vertical flip, i.e. a mirror and a 180° turn —, software that flips,
// a mirror or a diagonal in the optics) finds its patterns and fails every verification.
// A mirrored image is the image of a camera whose x axis is reversed: its points are
// mirrored back, x → (width − 1) − x (about the image centre column, which stays in place),
// and identified as an ordinary image with the identifier's camera — so that camera, its
// principal point and distortion are those of the un-mirrored image. The answer
// (FrameSolution::mirrored = true) is the un-mirrored camera's: q maps ICRS to the
// right-handed frame x = the mirrored image's left (−x), y = down, z = boresight; the
// matched point indices are the given points'. kAuto searches the normal parity first and
// the mirrored one only when it gives no answer (an ordinary image costs nothing more), with
// each search's false-match threshold halved (Bonferroni over the two searches: the bound
// reported is 2·k·P), so the probability of a false attitude stays ≤ false_match_threshold
// over both, and an ordinary image is solved as mirrored (or a mirrored one as ordinary) only
// through such a false match.
//
// Pixel convention: DESIGN.md (centre of the top-left pixel = (0, 0)). Quaternions: Hamilton,
// scalar first, inertial → sensor.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "startrail/attitude/camera_refinement.h"
#include "startrail/attitude/estimation.h"
#include "startrail/attitude/match_screening.h"
#include "startrail/attitude/pattern_database.h"
#include "startrail/core/star_point.h"
#include "startrail/geometry/camera.h"

namespace startrail {

// Which image parities lost-in-space searches (see above).
enum class Parity { kNormal, kMirrored, kAuto };
const char* to_string(Parity parity);  // "normal", "mirrored", "auto"
// "normal", "mirrored" or "auto"; Error otherwise.
Parity parse_parity(const std::string& text);

// The points of an image mirrored left-right: x → (width − 1) − x (y, flux, flags, σ kept).
// Its own inverse.
std::vector<StarPoint> mirror_points_x(const std::vector<StarPoint>& points, int width);

struct SolveOptions {
  // Relative uncertainty of the camera's focal length (field of view), ±. Default 7 %.
  double fov_tolerance = 0.07;
  // Brightest (thinned) points whose 4-subsets are tried. tetra3's users report failures
  // with its default 8; 15 costs little here.
  int pattern_checking_stars = 15;
  // Verification match radius, pixels; 0 = 1 % of the image width, at least 4 px.
  double match_radius_px = 0;
  // Final matching radius floor, pixels (the radius narrows to max(this, 5·RMS residual)).
  double final_radius_px = 3.0;
  // Bound on the probability of accepting a false attitude per frame (see above).
  double false_match_threshold = 1e-6;
  // Fewest matched stars (pattern included) for an answer.
  int min_matches = 5;
  // Refine the focal length from the matched stars (needed when the field is only known
  // roughly; off: the camera's focal length is trusted).
  bool refine_focal_length = true;
  // Joint camera refinement of step 6. Default: parameters = focal only, i.e. no joint step
  // (the focal length is refined as in step 5 when refine_focal_length is set).
  CameraRefinementOptions camera_refinement;
  // Step 7 (a): leave out of the fit a matched star with another database star (V < the
  // database's limit; match_screening.h says why no magnitude cut) closer than
  // max(unresolved_radius_px, unresolved_aperture_factor · √(pixels / π)) pixels, pixels the
  // point's component size (0 when unknown). 8 px: the extractor's matched filter (σ 1 px)
  // merges pairs up to ≈ 8 px apart into one component (extract/detection.h: a 6:1 pair
  // 7.8 px apart); the aperture term scales it for wider images (defocused lenses, bright
  // stars): two images whose apertures of radius √(pixels/π) overlap are one component.
  // 0 = keep all.
  double unresolved_radius_px = 8.0;
  double unresolved_aperture_factor = 2.0;
  // Step 7 (b): leave out points with any of these flags (core/star_point.h; 0 = none).
  // kFlagBlended: two maxima in one component, so the centroid is the pair's.
  std::uint32_t excluded_flags = kFlagBlended;
  // Step 7 (c): reject matched stars whose residual exceeds this many σ (each point's σ,
  // scaled by max(1, the frame's robust σ scale) when reject_robust_scale; 0 = none).
  double reject_sigma = 5.0;
  bool reject_robust_scale = true;
  // Centroid σ used when a point's sigma_xy is 0 (unknown), pixels.
  double default_sigma_px = 1.0;
  // Parities lost-in-space searches. kAuto: normal, then mirrored if the normal search gives
  // no answer, each at half the false-match threshold. The library's default is the normal
  // parity only (a star sensor's parity is fixed; `startrail solve` defaults to kAuto).
  Parity parity = Parity::kNormal;
  // Give up lost-in-space after this many candidate verifications or this much time (each
  // parity searched has its own).
  int max_candidates = 2000;
  double max_time_ms = 500;
  // solve_sequence: track from the previous frame (false: lost-in-space every frame).
  bool tracking = true;
  // Tracking: match radius around the predicted positions, pixels.
  double track_radius_px = 15;
  // Observer velocity (km/s, ICRS axes) at a frame time (s) for stellar aberration of the
  // catalog directions; empty = none (the attitude is then relative to mean places).
  std::function<Eigen::Vector3d(double time_s)> observer_velocity_km_s;
};

enum class SolveMode { kNone, kLostInSpace, kTracking };
const char* to_string(SolveMode mode);  // "none", "lost_in_space", "tracking"

struct StarMatch {
  std::size_t point = 0;   // index into the frame's points (as given)
  std::uint32_t star = 0;  // index into the database catalog
  long long hip = 0;
  double residual_arcsec = 0;
};

struct FrameSolution {
  int frame = 0;
  double time_s = 0;
  bool solved = false;
  SolveMode mode = SolveMode::kNone;
  std::string reason;                                     // why not solved (empty when solved)
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();  // inertial → sensor
  Eigen::Matrix3d covariance_rad2 = Eigen::Matrix3d::Zero();
  double sigma_cross_arcsec = 0, sigma_roll_arcsec = 0;
  // A-posteriori σ: the σ above scaled by √(reduced χ²) of the final fit's residuals
  // (estimation.h). It agrees with the a-priori one when the centroid σ are right, and
  // grows when they are too small or a matched point is not the star (an unresolved double,
  // a blend). NaN with fewer than 2 matched stars.
  double sigma_cross_posterior_arcsec = 0, sigma_roll_posterior_arcsec = 0;
  double reduced_chi2 = 0;  // of the final fit (2n − 3 degrees of freedom)
  int matched = 0;
  double residual_arcsec = 0;  // RMS angle between measured and catalog directions
  double focal_px = 0;         // focal length used in the final fit
  CameraModel camera;          // camera of the final fit (refined parameters in)
  // Parameters of `camera` fitted to this frame's stars: the joint step's freed set when it
  // was applied, else focal (refine_focal_length, ≥ 6 stars) or none.
  CameraParameters camera_refined{.focal = false};
  // Step 6 diagnostics (valid = false when not run or not applied; notes say why). When
  // applied, covariance_rad2 and the σ above are the attitude block of the joint fit
  // (marginal over the freed camera parameters, from the stated centroid σ); otherwise
  // QUEST's, marginal over the focal length when it was fitted (focal_attitude.h).
  CameraRefinementSummary camera_refinement;
  double false_match_probability = 1;  // the bound k·P of the accepted hypothesis (×2 kAuto)
  // The points were identified mirrored (x → width − 1 − x): q, camera and the residuals are
  // the un-mirrored image's (see Parity above).
  bool mirrored = false;
  int parities_tried = 0;  // lost-in-space: parity searches run (1, or 2 for kAuto); tracking 0
  std::vector<StarMatch> matches;  // the stars of the final fit (step 7's left out)
  // Step 7: identified stars left out of the final fit, by reason (a), (b), (c).
  int dropped_unresolved = 0, dropped_flagged = 0, dropped_outliers = 0;
  int points = 0;               // points of the frame used
  int patterns_tried = 0;       // image 4-subsets looked up
  int candidates_verified = 0;  // catalog hypotheses verified
  double time_ms = 0;           // wall time of this frame
};

class StarIdentifier {
 public:
  // The database must outlive the identifier. Validates the camera.
  StarIdentifier(const PatternDatabase& database, CameraModel camera, SolveOptions options = {});

  FrameSolution lost_in_space(const std::vector<StarPoint>& points) const;
  // Tracking from a predicted attitude (and the focal length to use, 0 = the camera's).
  // previous_camera: the camera `predicted` was estimated with (a refined one, from
  // FrameSolution::camera), used to predict the star positions; null = this camera.
  // mirrored: the points are those of a mirrored image and `predicted` the un-mirrored
  // camera's attitude (a previous FrameSolution::mirrored); the parity is not searched.
  FrameSolution track(const std::vector<StarPoint>& points, const Eigen::Quaterniond& predicted,
                      double focal_px = 0, const CameraModel* previous_camera = nullptr,
                      bool mirrored = false) const;

  const CameraModel& camera() const { return camera_; }
  const SolveOptions& options() const { return options_; }

 private:
  struct Prepared;
  Prepared prepare(const std::vector<StarPoint>& points, FrameSolution& out) const;
  // One parity's search: points as given, bounds multiplied by `hypothesis_factor`.
  FrameSolution lost_in_space_one_parity(const std::vector<StarPoint>& points,
                                         double hypothesis_factor) const;
  bool refine(const Prepared& pts, Eigen::Quaterniond q, double focal_px, double radius_px,
              int iterations, FrameSolution& out) const;
  template <class Finish>
  void refine_camera_jointly(const Prepared& pts, double verify_radius_px, double radius,
                             Finish& finish, FrameSolution& out) const;

  const PatternDatabase* db_;
  CameraModel camera_;
  SolveOptions options_;
  // Step 7 (a)'s neighbour separations of the database's stars, shared by copies.
  std::shared_ptr<const CatalogNeighbours> neighbours_;
};

// Per-frame solutions of a whole sequence: tracking from the previous solved frame (attitude
// propagated with the rate from the last two solved frames) when possible, lost-in-space
// otherwise. Points may come in any order; frames are solved in increasing frame number.
// A frame solved mirrored (options.parity) is tracked into the next with the same parity.
std::vector<FrameSolution> solve_sequence(const std::vector<StarPoint>& points,
                                          const CameraModel& camera,
                                          const PatternDatabase& database,
                                          const SolveOptions& options = {});

// RA, Dec of the boresight (+z) and roll, degrees, such that
// attitude_from_pointing(ra, dec, roll) == q (geometry/rotation.h: roll 0 = image up (−y)
// towards the north celestial pole; positive roll turns the sensor right-handedly about +z).
void pointing_from_attitude(const Eigen::Quaterniond& q, double& ra_deg, double& dec_deg,
                            double& roll_deg);

}  // namespace startrail
