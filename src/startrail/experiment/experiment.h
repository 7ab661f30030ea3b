#pragma once
// The paper's experiments, reproduced from images: simulate → extract → track → fit →
// correct → evaluate against the truth, over many seeds, for a list of correction methods.
//
//  paper     the paper's simulation (§3.2.1, Tables 1–2): the `paper` preset; the model is
//            fitted on the data set's own trajectories of ≥ N points (N = 100) and corrects
//            them (ε = 2 px).
//  transfer  the paper's real-data experiment (§3.2.2, Tables 3–5): fit on `paper-0702`
//            (N = 120, ε = 15 px), correct `paper-0702` itself (Table 3) and `paper-0712`
//            (Table 4, another day and sky of the same sensor).
//  sweep     the paper experiment over noise levels and numbers of fitted trajectories.
//
// Each (data set, method, seed) is evaluated with evaluate/correction_evaluation.h; the
// summaries are mean and sample standard deviation over the seeds (seeds whose statistic is
// undefined — no corrected point — are left out of that statistic and counted).
//
// Every experiment also compares the ATTITUDE before and after correction (the paper's
// Tables 6–7), unless ExperimentOptions::attitude.enabled is false: per data set and seed the
// stars are identified once and the attitude of every frame re-estimated from the same matched
// stars with the uncorrected points, each method's corrected points and the true positions
// (experiment/attitude_comparison.h, which states the rules), then graded against the true
// attitude. The sweep's cells of one noise level share its data sets, and with them the
// identification: one per (level, seed), then the re-estimation per cell (number of fitted
// trajectories) — the same code path as paper and transfer.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "startrail/evaluate/correction_evaluation.h"
#include "startrail/experiment/attitude_comparison.h"
#include "startrail/experiment/chain.h"
#include "startrail/experiment/correction_method.h"
#include "startrail/simulate/scenario.h"

namespace startrail {

struct ExperimentOptions {
  int seeds = 20;                // K data sets (seeds first_seed … first_seed + K − 1)
  std::uint64_t first_seed = 1;  //
  int frames = 0;                // frames per data set; 0 = the preset's (paper: 300)
  // Trajectories of at least this many points are used for the fit (all are corrected);
  // 0 = the first method's fit sample size N, as the paper (100 points per trajectory).
  int min_fit_points = 0;
  // Fit on at most this many trajectories (the longest ones); 0 = all.
  int max_fit_trajectories = 0;
  // Empty = the experiment's default methods (default_methods()).
  std::vector<CorrectionMethod> methods;
  // Applied to every scenario after the preset and seed (e.g. a sweep's noise level).
  std::function<void(ScenarioConfig&)> configure;
  CorrectionEvaluationOptions evaluation;
  ChainOptions chain;
  // Attitude before vs after correction (every experiment; enabled by default). The
  // database is built once per camera for the whole run.
  AttitudeComparisonOptions attitude;
  // Called after each seed with a one-line progress message (may be empty).
  std::function<void(const std::string&)> progress;
};

// The paper's ellipsoid model with the experiment's N and ε: `ellipsoid` (κ_A from the whole
// trajectory, the paper's Table 1) and `ellipsoid-w31` (κ_A from a 31-point window around each
// point, Tables 3–4).
std::vector<CorrectionMethod> default_methods(int samples, double epsilon_px, std::uint64_t seed);
// The same, followed by the kinematic model ("kinematic") for the camera and timing of
// `sensor`: both models side by side on the same data.
std::vector<CorrectionMethod> default_methods(int samples, double epsilon_px, std::uint64_t seed,
                                              const ScenarioConfig& sensor);

struct StatisticOverSeeds {
  double mean = 0, std = 0;  // sample std (n − 1); 0 for one seed; NaN when no seed has it
  int seeds = 0;             // seeds where the statistic was defined
  nlohmann::json to_json() const;
};
StatisticOverSeeds over_seeds(const std::vector<double>& values);  // NaNs are skipped

struct MethodOnDataset {
  std::string method;
  CorrectionEvaluation evaluation;
  std::vector<CorrectedPoint> points;  // as corrected (for the tables)
  std::string error;
  int fit_trajectories = 0;
  double seconds_fit = 0, seconds_per_point = 0;
};

struct DatasetRun {
  std::string name;  // "paper", "paper-0702", "paper-0712"
  std::uint64_t seed = 0;
  std::shared_ptr<const ChainResult> chain;  // shared by the cells of a sweep
  int trajectories_long = 0;                 // trajectories with ≥ min_fit_points points
  std::vector<MethodOnDataset> methods;
  // Attitude before / after per method (null when the attitude is off).
  std::shared_ptr<const DatasetAttitude> attitude;
};

struct SeedRun {
  std::uint64_t seed = 0;
  int fit_trajectories = 0;  // trajectories offered to the fit
  std::vector<DatasetRun> datasets;
  // Identification + re-estimation of all its data sets, wall; in a sweep cell the
  // re-estimation only (the identification, shared by the cells, is SweepResult's).
  double seconds_attitude = 0;
};

struct ExperimentResult {
  std::string experiment;  // "paper" / "transfer" / a sweep cell's label
  std::string fit_preset;
  std::vector<std::string> datasets;  // corrected data sets, in table order
  std::vector<std::string> methods;
  int samples = 0;
  double epsilon_px = 0;
  int frames = 0;
  std::vector<SeedRun> seeds;
  double seconds = 0;
  // Attitude: whether it was compared, its variants (kUncorrectedVariant, the methods,
  // kTruePositionsVariant), and the one-off database build (wall, count).
  bool attitude = false;
  std::vector<std::string> attitude_variants;
  double seconds_attitude_database = 0;
  int attitude_database_builds = 0;

  // Over seeds, for (data set, method): key → statistic. Keys: rms_before_px,
  // rms_after_px (status corrected), fraction_corrected, rms_all_before_px,
  // rms_all_after_px (every matched point), paper_metric_before_px2, paper_metric_after_px2,
  // rms_along_before_px, rms_along_after_px, rms_across_before_px, rms_across_after_px,
  // mean_before_px, mean_after_px, mse_before_px2, mse_after_px2, trajectories,
  // fit_trajectories, us_per_point.
  std::vector<std::pair<std::string, StatisticOverSeeds>> statistics(
      const std::string& dataset, const std::string& method) const;
  // Attitude over seeds, for (data set, variant): key → statistic. Keys (per seed first, then
  // mean ± sample std over the seeds): fraction_solved (frames solved / frames), matched_per_frame,
  // fraction_stars_moved (matched stars at a position other than the measured one),
  // mean_abs_q0 … mean_abs_q3 (the paper's Table 7 metric: mean |q̂_k − q_k| over the solved
  // frames, q̂ sign-aligned), mean_abs_q (their mean, the paper's "combined"), total_, cross_,
  // roll_ × mean_, rms_, p95_, median_ + arcsec (error angle; cross = between the boresights,
  // roll = twist about it, |.|; the median is robust to the few frames a gross point error —
  // a blend — dominates), predicted_cross_rms_arcsec, predicted_roll_rms_arcsec (RMS of the
  // covariance's σ), wrong_over_1deg (frames), fraction_frames_improved (frames whose error is
  // below the uncorrected one's; NaN for it), star_error_rms_px, star_error_common_rms_px,
  // star_sigma_rms_px (the matched stars' position errors and weights, attitude_comparison.h),
  // and, paired per seed (this variant − uncorrected):
  // total_rms_change_arcsec, cross_rms_change_arcsec, roll_rms_change_arcsec,
  // mean_abs_q_change; then posterior_cross_rms_arcsec, posterior_roll_rms_arcsec (RMS of
  // the a-posteriori σ, reduced-χ² scaled), reduced_chi2_mean, and measured RMS / predicted
  // RMS: cross_over_predicted, roll_over_predicted, cross_over_posterior, roll_over_posterior.
  // Empty when the attitude was not compared.
  std::vector<std::pair<std::string, StatisticOverSeeds>> attitude_statistics(
      const std::string& dataset, const std::string& variant) const;
  // summary.json: format startrail.experiment-summary v1; top-level rms_before_px,
  // rms_after_px, fraction_corrected of the main data set (the last) and first method, and
  // every statistic per data set and method. Key "attitude": {enabled; when enabled also
  // variants, rule (how the positions of each variant are chosen), database_seconds,
  // database_builds, seconds_per_seed {mean, std, seeds} (identification + re-estimation of a
  // seed's data sets), main {dataset}, by_dataset {data set: {variant: {key: {mean, std,
  // seeds}}}} with the keys of attitude_statistics()}.
  nlohmann::json summary_json() const;
  std::string to_text() const;  // the before/after table over seeds
};

// Runs one experiment: fit on `fit_preset`, correct each of `correct_presets` (the fit data
// set itself when it is listed). Throws Error for an unknown preset, bad options or no catalog.
ExperimentResult run_experiment(const std::string& experiment, const std::string& fit_preset,
                                const std::vector<std::string>& correct_presets, int samples,
                                double epsilon_px, const ExperimentOptions& options);

ExperimentResult run_paper_experiment(const ExperimentOptions& options);     // N 100, ε 2
ExperimentResult run_transfer_experiment(const ExperimentOptions& options);  // N 120, ε 15

// Tables into `dir` (created atomically, replaced as a whole): paper → table1.csv (corrected
// points: true / before / after per method, µs per point), table2.csv (statistics per seed,
// data set, method, status group); transfer → table3.csv (paper-0702 by its own model),
// table4.csv (paper-0712 by the 0702 model), table5.csv (statistics, with the paper's
// σx, σy of the after − before differences); both → summary.json, report.md, and with the
// attitude: table6.csv (the paper's Table 6, one row per seed, data set and identified frame:
// seed,dataset,frame,time_s,matched, q0_true…q3_true, then for each variant V in before,
// after_<method>…, from_true_points: q0_V…q3_V, err_V_arcsec, cross_V_arcsec, roll_V_arcsec
// (roll signed)) and table7.csv (the paper's Table 7 over seeds, one row per data set and
// method, plus one for true-positions: dataset,method,seeds,fraction_solved, then for C in
// q0…q3, q (the mean of the four): C_before_mean, C_before_std, C_after_mean, C_after_std,
// q_reduction_percent (of the combined means, as the paper's 52.3 %), then total_rms_,
// cross_rms_, roll_rms_ × before/after × mean/std in arcsec, and *_change_* (after − before,
// paired per seed) mean/std).
// before_commit (optional) is called with the staging folder once every file is in it and
// before the folder replaces `dir`, so a further output (the CLI's report.html, made from
// the files) is committed with them or not at all. force: replace a non-empty `dir` that
// startrail did not write (--force; core/atomic_output.h).
using BeforeCommit = std::function<void(const std::filesystem::path& staging)>;
void write_experiment(const ExperimentResult& result, const std::filesystem::path& dir,
                      const BeforeCommit& before_commit = {}, bool force = false);

// The attitude columns of sweep.csv (keys of ExperimentResult::attitude_statistics): frames
// solved, error angle mean / RMS in arcsec, the paper's Table 7 mean |Δq| per component and
// combined, and the change against uncorrected paired per seed.
inline constexpr const char* kSweepAttitudeKeys[] = {"fraction_solved",
                                                     "matched_per_frame",
                                                     "cross_mean_arcsec",
                                                     "cross_rms_arcsec",
                                                     "roll_mean_arcsec",
                                                     "roll_rms_arcsec",
                                                     "total_rms_arcsec",
                                                     "mean_abs_q0",
                                                     "mean_abs_q1",
                                                     "mean_abs_q2",
                                                     "mean_abs_q3",
                                                     "mean_abs_q",
                                                     "cross_rms_change_arcsec",
                                                     "roll_rms_change_arcsec",
                                                     "fraction_frames_improved"};

struct SweepLevel {
  std::string label;  // e.g. "image_power 5 dB (paper)"
  SnrReference reference = SnrReference::kImagePower;
  double snr_db = 5;
};
struct SweepOptions {
  ExperimentOptions base;  // seeds, frames, methods, ...
  // Default: mean_peak 5 dB, mean_peak 15 dB, image_power 5 dB (the paper's), image_power
  // 20 dB, image_power 40 dB (nearly noise-free).
  std::vector<SweepLevel> levels;
  // Numbers of fitted trajectories (the longest ones); 0 = all. Default {6, 10, 20, 0}.
  std::vector<int> fit_trajectories;
};
struct SweepResult {
  std::vector<SweepLevel> levels;
  std::vector<int> fit_trajectories;
  // Level-major, then fit_trajectories. With the attitude, each cell's attitude statistics
  // are ExperimentResult::attitude_statistics("paper", variant).
  std::vector<ExperimentResult> cells;
  // Attitude (base.attitude.enabled): variants as in ExperimentResult; the identifications
  // (one per level and seed, wall each, level-major), the cells' re-estimations (wall, all)
  // and the one-off database build.
  bool attitude = false;
  std::vector<std::string> attitude_variants;
  std::vector<double> seconds_attitude_identify;
  double seconds_attitude_estimate = 0;
  double seconds_attitude_database = 0;
  int attitude_database_builds = 0;
  double seconds = 0;  // the whole sweep, wall
  // format startrail.sweep-summary v1: cells [{level, snr_reference, snr_db,
  // fit_trajectories_max, seeds, methods {method: {key: {mean, std, seeds}}} (the keys of
  // ExperimentResult::statistics), and with the attitude: attitude {variant: {key: {mean,
  // std, seeds}}} (the keys of ExperimentResult::attitude_statistics)}], attitude {enabled;
  // when enabled also variants, rule, database_seconds, database_builds, identifications,
  // identify_seconds {mean, std, seeds} (per level and seed), estimate_seconds (all cells)}.
  nlohmann::json summary_json() const;
  std::string to_text() const;
};
// The paper experiment (N 100, ε 2) over the levels × numbers of trajectories. Each level's
// data sets are simulated once and reused for every number of trajectories, and so is the
// identification of their stars (with the attitude).
SweepResult run_sweep(const SweepOptions& options);
// sweep.csv (one row per level × J × method: level, snr_reference, snr_db,
// fit_trajectories_max, method, seeds, then <key>_mean, <key>_std for the point statistics
// rms_before_px, rms_after_px, fraction_corrected, rms_all_before_px, rms_all_after_px,
// paper_metric_before_px2, paper_metric_after_px2, rms_along_after_px, rms_across_after_px,
// trajectories, fit_trajectories) + summary.json + report.md into `dir`. With the attitude the
// rows of a cell are its attitude variants (uncorrected, the methods, true-positions; the
// point columns empty in the two that are not methods) and the columns go on with <key>_mean,
// <key>_std for the attitude statistics of kSweepAttitudeKeys.
void write_sweep(const SweepResult& result, const std::filesystem::path& dir,
                 const BeforeCommit& before_commit = {}, bool force = false);

}  // namespace startrail
