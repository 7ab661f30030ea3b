#pragma once
// Attitude before vs after correction on one simulated data set — the paper's Tables 6–7 —
// for every correction method side by side on the same data:
//  1. identification, once per data set: solve_sequence (attitude/star_identifier.h: tracking
//     from frame to frame, lost-in-space when tracking fails) on the extracted points of the
//     data set (those touching the image border left out, see drop_edge_points), against a
//     pattern database built once per camera (AttitudeDatabaseCache);
//  2. re-estimation of every identified frame from the SAME matched stars (less those with an
//     unresolved catalog neighbour, flagged blended, or a > 5 σ residual: see the options; the
//     rules of the identifier's own screening, attitude/match_screening.h, which the
//     identification here leaves off so that the positions it is judged on decide),
//     once per variant of
//     their positions: QUEST with its Shuster covariance (attitude/estimation.h), each star
//     weighted by its extracted centroid σ (the same weights in every variant), the camera's
//     focal length (known in simulation; not refined from the points), catalog directions
//     aberrated exactly as the simulator does. Only the point positions differ between the
//     variants, so a difference is the correction's effect and nothing else:
//       uncorrected     the extracted centroids (the paper's "before")
//       <method>        that method's x_corr, y_corr for the points it corrected (status
//                       `corrected`); every other matched point — not corrected by it, or on no
//                       trajectory — keeps its measured position. One rule for every method.
//       true-positions  the simulator's mid-exposure positions of the same stars (matched by
//                       HIP number): the floor of catalog, aberration, camera model and
//                       estimator (≈ 0.01″), so a method's error is all from its positions
//  3. every variant graded against the simulator's true attitude of every frame
//     (attitude/attitude_metrics.h): the paper's metric (mean |Δq| per quaternion component,
//     its Table 7), the error angle total / cross-boresight / roll (arcsec: mean, RMS, p95),
//     and the fraction of frames solved. A frame that was not identified is unsolved in every
//     variant, so fraction_solved is the identification's, the same in every row.
#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "startrail/attitude/attitude_metrics.h"
#include "startrail/attitude/pattern_database.h"
#include "startrail/attitude/star_identifier.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/experiment/chain.h"

namespace startrail {

inline constexpr const char* kUncorrectedVariant = "uncorrected";
inline constexpr const char* kTruePositionsVariant = "true-positions";

struct AttitudeComparisonOptions {
  bool enabled = true;    // false: the experiments skip the attitude (`--no-attitude`)
  double max_vmag = 6.5;  // catalog limit of the database (as `startrail attitude --mag`)
  // Pattern stars per field of the database (PatternDatabaseOptions; fewer: faster build,
  // for tests).
  int pattern_stars_per_fov = PatternDatabaseOptions{}.pattern_stars_per_fov;
  // Leave out of the attitude (identification and every variant alike) the points flagged
  // kFlagEdge: a star image cut by the image border has its centroid pulled inwards by up to
  // ≈ 0.9 px in the paper preset (30 × the typical error), and those few stars dominated the
  // RMS attitude error of every row. A star sensor discards them too.
  bool drop_edge_points = true;
  // Leave out of the re-estimation (every variant alike) the matched stars that have another
  // catalog star of the database within this many pixels (0 = keep all): the extractor sees
  // such a pair as one point at their photocentre, up to half the separation from either
  // star — in the paper preset HIP 115125/115126 (0.2 px apart) gave a 0.11 px error with a
  // σ of 0.006 px (18 σ) in a third of the frames and doubled the RMS attitude error. Star
  // sensors' guide catalogs drop such pairs too. 8 px: the matched filter merges pairs up to
  // ≈ 8 px apart into one component (detection.h).
  double unresolved_radius_px = 8.0;
  // Leave out of the re-estimation the matched points the extractor flagged blended (two
  // maxima in one component, kFlagBlended): their centroid is the pair's, not the star's.
  // Streaks merge with neighbours farther apart than static stars (smear + 8 px); in a
  // 2°/s slew (10 px streaks) they were 9 % of the points, at 2.5 × their σ RMS.
  bool drop_blended_points = true;
  // Leave out of the re-estimation (every variant alike) the matched stars whose residual from
  // the attitude of the measured positions exceeds this many times their σ (the worst first,
  // refitted after each, σ scaled by max(1, the frame's robust σ scale) as in the identifier:
  // attitude/match_screening.h; 0 = keep all). A residual of 5 σ has a chance of 4e-6 for a star
  // whose σ is right; what it removes are gross centroid errors the σ does not describe: faint
  // stars merged with noise, stars on the wings of a very bright one (2°/s slew, frames with a V ≈
  // 0 star: errors of 0.5–2.5 px at σ 0.06–0.2 px).
  double reject_sigma = 5.0;
  // Identification options; observer_velocity_km_s is replaced by the scenario's (when it
  // renders aberration), as `startrail attitude --camera scenario.json` does.
  SolveOptions solve;
};

// Pattern databases of an experiment run: built once per camera field, catalog folder and
// magnitude limit (the first time a scenario needs it), then reused; a scenario at another
// epoch gets a copy with its star directions re-propagated (PatternDatabase::set_epoch), which
// shares the patterns.
class AttitudeDatabaseCache {
 public:
  explicit AttitudeDatabaseCache(const AttitudeComparisonOptions& options) : options_(options) {}
  // Throws Error for a missing catalog.
  const PatternDatabase& for_scenario(const ScenarioConfig& config);
  int builds() const { return builds_; }
  double seconds_build() const { return seconds_build_; }  // wall time of the builds

 private:
  AttitudeComparisonOptions options_;
  std::map<std::string, PatternDatabase> built_;     // by camera field and catalog folder
  std::map<std::string, PatternDatabase> at_epoch_;  // … and epoch
  int builds_ = 0;
  double seconds_build_ = 0;
};

// A set of point positions to solve the attitude from: a method's corrected points.
struct PositionVariant {
  std::string name;
  const std::vector<CorrectedPoint>* points = nullptr;
};

struct AttitudeVariant {
  std::string name;  // kUncorrectedVariant, a method's name, kTruePositionsVariant
  // One per identified frame, in frame order (the same frames in every variant); solved is
  // false only if the re-estimation failed (degenerate geometry).
  std::vector<AttitudeRecord> frames;
  AttitudeEvaluation evaluation;  // against DatasetAttitude::truth
  int stars = 0;                  // matched stars used, all frames
  int stars_moved = 0;            // of them, at a position other than the measured one
  // Position errors of the matched stars against their true (mid-exposure) positions, px:
  // RMS distance over all stars, and RMS over frames of the length of the frame's mean error
  // vector (the common shift of a frame's stars, which turns the boresight and does not
  // average down with more stars); the RMS of the σ the stars are weighted with (the
  // covariance's input). NaN where no star has a truth entry.
  double star_error_rms_px = 0, star_error_common_rms_px = 0, star_sigma_rms_px = 0;
  // The a-posteriori covariance (attitude/estimation.h: the a-priori one scaled by each
  // frame's reduced χ²): RMS over the solved frames of its σ cross-boresight and roll
  // (arcsec), and the mean χ²/ν. NaN when no frame has ν > 0.
  double posterior_cross_rms_arcsec = 0, posterior_roll_rms_arcsec = 0, reduced_chi2_mean = 0;
  // Solved frames whose error angle is below the uncorrected one's (paired, frame by frame);
  // NaN for the uncorrected variant itself.
  double fraction_frames_improved = 0;
};

// Step 1 on one data set and the choice of stars of step 2: the identified frames and the
// matched stars (with their catalog directions and weights) that every variant is re-estimated
// from. Made once per data set (identify_attitude_stars) and shared by every re-estimation of
// it: the variants of one comparison, and the cells of a sweep that correct the same data set
// with different fits (experiment.h).
// What the identification and screening kept and left out, per data set.
struct AttitudeStarCounts {
  int frames_identified = 0;
  double focal_px = 0;               // focal length of every re-estimation (the camera's), px
  int points_dropped_edge = 0;       // extracted points left out (drop_edge_points)
  int stars_dropped_unresolved = 0;  // matched stars left out (unresolved_radius_px)
  int stars_dropped_blended = 0;     // matched stars left out (drop_blended_points)
  int stars_rejected = 0;            // matched stars left out (reject_sigma)
};

struct AttitudeStars : AttitudeStarCounts {
  struct Star {
    std::size_t point = 0;     // index into chain.points
    Eigen::Vector3d inertial;  // catalog direction, aberrated at the frame time
    double sigma_rad = 0;      // the extracted centroid σ over the focal length
    long long truth = -1;      // index into chain.truth (true-positions), -1 if none
  };
  struct Frame {
    int frame = 0;
    double time_s = 0;
    std::vector<Star> stars;  // after the screening (unresolved, blended, reject_sigma)
  };
  // Every frame with points, frame order; identified with no screening of its own, its
  // dropped_* are step 2's (the stars every variant leaves out).
  std::vector<FrameSolution> identification;
  std::vector<Frame> frames;     // the identified frames, frame order
  std::size_t chain_points = 0;  // points of the chain identified (the re-estimation checks)
  double seconds_identify = 0;   // wall: identification and screening
};

// The counts (AttitudeStarCounts) are those of `stars`.
struct DatasetAttitude : AttitudeStarCounts {
  std::vector<TruthAttitude> truth;  // every frame of the data set
  // Step 1, shared with every other re-estimation of the data set.
  std::shared_ptr<const AttitudeStars> stars;
  std::vector<AttitudeVariant> variants;  // uncorrected, the methods in order, true-positions
  int corrected_unmatched = 0;  // corrected points not found among the extracted (0 expected)
  int true_missing = 0;         // matched stars without a truth entry (dropped, 0 expected)
  // Wall: the identification (stars->seconds_identify, spent once however many
  // re-estimations share it) and this re-estimation.
  double seconds_identify = 0, seconds_estimate = 0;
  const AttitudeVariant* variant(std::string_view name) const;  // nullptr if absent
};

// The comparison of the header on one data set: identify_attitude_stars, then
// reestimate_attitude. `methods` are the variants' corrected points (CorrectedPoint::point as
// extracted, i.e. equal to points of chain.points); their names must differ from
// kUncorrectedVariant and kTruePositionsVariant. Throws Error for a database that does not fit
// the camera.
DatasetAttitude compare_attitude(const ChainResult& chain,
                                 const std::vector<PositionVariant>& methods,
                                 const PatternDatabase& database,
                                 const AttitudeComparisonOptions& options = {});
// Step 1 and the screening of step 2, once per data set.
AttitudeStars identify_attitude_stars(const ChainResult& chain, const PatternDatabase& database,
                                      const AttitudeComparisonOptions& options = {});
// Steps 2–3 from identified stars: the uncorrected, each method's and the true positions.
// `stars` must come from identify_attitude_stars on this `chain` (Error otherwise, and for a
// reserved name or a method without points, as compare_attitude).
DatasetAttitude reestimate_attitude(const ChainResult& chain,
                                    std::shared_ptr<const AttitudeStars> stars,
                                    const std::vector<PositionVariant>& methods);

// The statistics of one variant on one data set, in a fixed order (NaN where undefined): the
// keys of ExperimentResult::attitude_statistics() (experiment.h documents them), per seed.
std::vector<std::pair<std::string, double>> attitude_values(const DatasetAttitude& attitude,
                                                            const AttitudeVariant& variant);
// One variant's attitudes as frame solutions (for attitude/attitude_file.h write_attitude_csv,
// what `startrail attitude` writes): every frame of the identification, with the variant's
// quaternion, σ and residual, the identification's mode, matches and false-match bound.
std::vector<FrameSolution> variant_solutions(const DatasetAttitude& attitude,
                                             const AttitudeVariant& variant);
// A plain-text table of every variant of one data set (for reports).
std::string attitude_table(const DatasetAttitude& attitude);

}  // namespace startrail
