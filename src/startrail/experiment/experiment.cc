#include "startrail/experiment/experiment.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>

#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

nlohmann::json num(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

std::string csv_num(double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : ""; }

using Statistics = std::vector<std::pair<std::string, StatisticOverSeeds>>;
std::map<std::string, StatisticOverSeeds> by_key(const Statistics& statistics) {
  return {statistics.begin(), statistics.end()};
}

std::string mean_pm_std(const StatisticOverSeeds& x, int digits) {
  return fmt::format("{:.{}f} ± {:.{}f}", x.mean, digits, x.std, digits);
}

// The `count` longest trajectories with ≥ min_points points (all when count = 0), longest
// first, ties by id.
std::vector<Trajectory> fit_selection(const std::vector<Trajectory>& all, int min_points,
                                      int count) {
  std::vector<Trajectory> t;
  for (const Trajectory& x : all)
    if (static_cast<int>(x.size()) >= min_points) t.push_back(x);
  std::stable_sort(t.begin(), t.end(),
                   [](const Trajectory& a, const Trajectory& b) { return a.size() > b.size(); });
  if (count > 0 && static_cast<int>(t.size()) > count) t.resize(static_cast<std::size_t>(count));
  return t;
}

ScenarioConfig scenario_for(const std::string& preset, std::uint64_t seed,
                            const ExperimentOptions& o) {
  ScenarioConfig c = scenario_preset(preset);
  c.seed = seed;
  c.attitude.seed = seed;
  if (o.frames > 0) c.imaging.frames = o.frames;
  if (o.configure) o.configure(c);
  c.validate();
  return c;
}

void check_options(const ExperimentOptions& o) {
  if (o.seeds < 1) throw Error(fmt::format("experiment: seeds must be >= 1, got {}", o.seeds));
  if (o.frames < 0) throw Error(fmt::format("experiment: frames must be >= 0, got {}", o.frames));
  if (o.min_fit_points < 0 || o.max_fit_trajectories < 0) {
    throw Error("experiment: min_fit_points and max_fit_trajectories must be >= 0");
  }
  for (const CorrectionMethod& m : o.methods) {
    if (m.name.empty() || !m.run) throw Error("experiment: a correction method has no name or run");
    for (char ch : m.name) {
      if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '_')) {
        throw Error(
            fmt::format("experiment: method name '{}': use letters, digits, - and _", m.name));
      }
    }
    if (o.attitude.enabled && (m.name == kUncorrectedVariant || m.name == kTruePositionsVariant))
      throw Error(
          fmt::format("experiment: method name '{}' is reserved for the attitude rows", m.name));
  }
}

// A data set of one seed to correct, with its identified stars when the attitude is compared.
struct DatasetInput {
  std::string name;
  std::shared_ptr<const ChainResult> chain;
  std::shared_ptr<const AttitudeStars> stars;  // null: attitude off
};

// Step 1 of the attitude comparison on one data set, against the run's database (null when the
// attitude is off). Done once per data set and seed, whatever uses it.
std::shared_ptr<const AttitudeStars> identify_stars(const ChainResult& chain,
                                                    AttitudeDatabaseCache* cache,
                                                    const AttitudeComparisonOptions& options) {
  if (!cache) return nullptr;
  return std::make_shared<const AttitudeStars>(
      identify_attitude_stars(chain, cache->for_scenario(chain.config), options));
}

// The attitude rows: uncorrected, the methods in order, true-positions.
std::vector<std::string> attitude_variants_of(const std::vector<std::string>& methods) {
  std::vector<std::string> v = {kUncorrectedVariant};
  v.insert(v.end(), methods.begin(), methods.end());
  v.push_back(kTruePositionsVariant);
  return v;
}

// Fits every method on the fit data set's selection and corrects each data set; where the
// data set's stars are identified, re-estimates the attitude from each method's points
// (SeedRun::seconds_attitude: the re-estimations; the caller adds the identifications).
SeedRun evaluate_seed(std::uint64_t seed, const std::vector<DatasetInput>& datasets,
                      const ChainResult& fit_chain, const std::vector<CorrectionMethod>& methods,
                      int min_fit_points, int max_fit, const CorrectionEvaluationOptions& eo) {
  SeedRun s;
  s.seed = seed;
  const std::vector<Trajectory> fit_on =
      fit_selection(fit_chain.trajectories, min_fit_points, max_fit);
  s.fit_trajectories = static_cast<int>(fit_on.size());
  for (const DatasetInput& in : datasets) {
    const ChainResult& chain = *in.chain;
    DatasetRun d;
    d.name = in.name;
    d.seed = seed;
    d.chain = in.chain;
    for (const Trajectory& t : chain.trajectories)
      if (static_cast<int>(t.size()) >= min_fit_points) ++d.trajectories_long;
    for (const CorrectionMethod& m : methods) {
      MethodOutcome out = m.run(fit_on, chain.trajectories);
      MethodOnDataset r;
      r.method = m.name;
      r.error = out.error;
      r.fit_trajectories = out.fit_trajectories;
      r.seconds_fit = out.seconds_fit;
      r.seconds_per_point =
          out.points.empty() ? 0 : out.seconds_correct / static_cast<double>(out.points.size());
      r.evaluation = evaluate_correction(out.points, chain.truth, eo);
      r.points = std::move(out.points);
      d.methods.push_back(std::move(r));
    }
    if (in.stars) {
      std::vector<PositionVariant> variants;
      for (const MethodOnDataset& m : d.methods) variants.push_back({m.method, &m.points});
      auto a =
          std::make_shared<const DatasetAttitude>(reestimate_attitude(chain, in.stars, variants));
      s.seconds_attitude += a->seconds_estimate;
      d.attitude = std::move(a);
    }
    s.datasets.push_back(std::move(d));
  }
  return s;
}

// How the positions of each attitude variant are chosen (summary.json).
constexpr const char* kAttitudeRule =
    "stars identified once per data set and seed from the extracted points; every variant "
    "re-estimates each identified frame from the same matched stars and weights (extracted "
    "centroid sigma), the camera's focal length; uncorrected = extracted centroids; a "
    "method = its x_corr,y_corr where it corrected the point, the measured position "
    "elsewhere; true-positions = the simulator's mid-exposure positions of the same stars";

double group_stat(const CorrectionEvaluation& e, const char* group,
                  double (*get)(const CorrectionGroup&)) {
  const CorrectionGroup* g = e.group(group);
  return g && g->before.n ? get(*g) : kNaN;
}

}  // namespace

std::vector<CorrectionMethod> default_methods(int samples, double epsilon_px, std::uint64_t seed) {
  EllipsoidFitOptions fit;
  fit.samples = samples;
  fit.seed = seed;
  EllipsoidCorrectOptions whole;
  whole.epsilon_px = epsilon_px;
  whole.window = 0;
  EllipsoidCorrectOptions windowed = whole;
  windowed.window = 31;
  return {ellipsoid_method("ellipsoid", fit, whole),
          ellipsoid_method("ellipsoid-w31", fit, windowed)};
}

std::vector<CorrectionMethod> default_methods(int samples, double epsilon_px, std::uint64_t seed,
                                              const ScenarioConfig& sensor) {
  std::vector<CorrectionMethod> methods = default_methods(samples, epsilon_px, seed);
  KinematicTiming timing;
  timing.exposure_s = sensor.imaging.exposure_s;
  timing.line_time_s = sensor.imaging.line_time_s;
  methods.push_back(kinematic_method("kinematic", sensor.camera, timing));
  return methods;
}

nlohmann::json StatisticOverSeeds::to_json() const {
  return {{"mean", num(mean)}, {"std", num(std)}, {"seeds", seeds}};
}

StatisticOverSeeds over_seeds(const std::vector<double>& values) {
  StatisticOverSeeds s;
  double sum = 0;
  for (double v : values)
    if (std::isfinite(v)) {
      sum += v;
      ++s.seeds;
    }
  if (s.seeds == 0) {
    s.mean = s.std = kNaN;
    return s;
  }
  s.mean = sum / s.seeds;
  double ss = 0;
  for (double v : values)
    if (std::isfinite(v)) ss += (v - s.mean) * (v - s.mean);
  s.std = s.seeds > 1 ? std::sqrt(ss / (s.seeds - 1)) : 0.0;
  return s;
}

std::vector<std::pair<std::string, StatisticOverSeeds>> ExperimentResult::statistics(
    const std::string& dataset, const std::string& method) const {
  using Get = double (*)(const CorrectionGroup&);
  struct Key {
    const char* name;
    const char* group;
    Get get;
  };
  static const Key keys[] = {
      {"rms_before_px", "corrected", [](const CorrectionGroup& g) { return g.before.rms_px; }},
      {"rms_after_px", "corrected", [](const CorrectionGroup& g) { return g.after.rms_px; }},
      {"rms_all_before_px", "all", [](const CorrectionGroup& g) { return g.before.rms_px; }},
      {"rms_all_after_px", "all", [](const CorrectionGroup& g) { return g.after.rms_px; }},
      {"paper_metric_before_px2", "corrected",
       [](const CorrectionGroup& g) { return g.before.paper_metric_px2; }},
      {"paper_metric_after_px2", "corrected",
       [](const CorrectionGroup& g) { return g.after.paper_metric_px2; }},
      {"rms_along_before_px", "corrected",
       [](const CorrectionGroup& g) { return g.before.rms_along_px; }},
      {"rms_along_after_px", "corrected",
       [](const CorrectionGroup& g) { return g.after.rms_along_px; }},
      {"rms_across_before_px", "corrected",
       [](const CorrectionGroup& g) { return g.before.rms_across_px; }},
      {"rms_across_after_px", "corrected",
       [](const CorrectionGroup& g) { return g.after.rms_across_px; }},
      {"mean_before_px", "corrected", [](const CorrectionGroup& g) { return g.before.mean_px; }},
      {"mean_after_px", "corrected", [](const CorrectionGroup& g) { return g.after.mean_px; }},
      {"mse_before_px2", "corrected", [](const CorrectionGroup& g) { return g.before.mse_px2; }},
      {"mse_after_px2", "corrected", [](const CorrectionGroup& g) { return g.after.mse_px2; }},
  };
  std::vector<std::pair<std::string, StatisticOverSeeds>> out;
  std::map<std::string, std::vector<double>> values;
  std::vector<double> fraction, trajectories, fit_traj, us;
  for (const SeedRun& s : seeds) {
    for (const DatasetRun& d : s.datasets) {
      if (d.name != dataset) continue;
      for (const MethodOnDataset& m : d.methods) {
        if (m.method != method) continue;
        for (const Key& k : keys)
          values[k.name].push_back(group_stat(m.evaluation, k.group, k.get));
        fraction.push_back(m.evaluation.fraction_corrected());
        trajectories.push_back(static_cast<double>(d.trajectories_long));
        fit_traj.push_back(m.error.empty() ? m.fit_trajectories : kNaN);
        us.push_back(m.seconds_per_point * 1e6);
      }
    }
  }
  for (const Key& k : keys) {
    out.emplace_back(k.name, over_seeds(values[k.name]));
    if (std::string(k.name) == "rms_after_px")
      out.emplace_back("fraction_corrected", over_seeds(fraction));
  }
  out.emplace_back("trajectories", over_seeds(trajectories));
  out.emplace_back("fit_trajectories", over_seeds(fit_traj));
  out.emplace_back("us_per_point", over_seeds(us));
  return out;
}

std::vector<std::pair<std::string, StatisticOverSeeds>> ExperimentResult::attitude_statistics(
    const std::string& dataset, const std::string& variant) const {
  std::vector<std::string> order;
  std::map<std::string, std::vector<double>> values;
  for (const SeedRun& s : seeds)
    for (const DatasetRun& d : s.datasets) {
      if (d.name != dataset || !d.attitude) continue;
      const AttitudeVariant* v = d.attitude->variant(variant);
      if (!v) continue;
      for (const auto& [k, x] : attitude_values(*d.attitude, *v)) {
        if (!values.count(k)) order.push_back(k);
        values[k].push_back(x);
      }
    }
  std::vector<std::pair<std::string, StatisticOverSeeds>> out;
  for (const std::string& k : order) out.emplace_back(k, over_seeds(values[k]));
  return out;
}

nlohmann::json ExperimentResult::summary_json() const {
  nlohmann::json j = {{"format", "startrail.experiment-summary"},
                      {"version", 1},
                      {"experiment", experiment},
                      {"fit_preset", fit_preset},
                      {"datasets_corrected", datasets},
                      {"methods", methods},
                      {"samples_per_trajectory", samples},
                      {"epsilon_px", epsilon_px},
                      {"frames", frames},
                      {"seeds", seeds.size()},
                      {"seconds", seconds}};
  if (!datasets.empty() && !methods.empty()) {
    for (const auto& [k, v] : statistics(datasets.back(), methods.front())) j[k] = v.to_json();
    j["main"] = {{"dataset", datasets.back()}, {"method", methods.front()}};
  }
  nlohmann::json per = nlohmann::json::object();
  for (const std::string& d : datasets) {
    for (const std::string& m : methods) {
      nlohmann::json s = nlohmann::json::object();
      for (const auto& [k, v] : statistics(d, m)) s[k] = v.to_json();
      per[d][m] = s;
    }
  }
  j["by_dataset"] = per;
  std::vector<std::string> errors;
  for (const SeedRun& s : seeds)
    for (const DatasetRun& d : s.datasets)
      for (const MethodOnDataset& m : d.methods)
        if (!m.error.empty())
          errors.push_back(fmt::format("seed {} {} {}: {}", s.seed, d.name, m.method, m.error));
  j["method_errors"] = errors;
  nlohmann::json att = {{"enabled", attitude}};
  if (attitude) {
    att["variants"] = attitude_variants;
    att["rule"] = kAttitudeRule;
    att["database_seconds"] = seconds_attitude_database;
    att["database_builds"] = attitude_database_builds;
    std::vector<double> per_seed;
    for (const SeedRun& s : seeds) per_seed.push_back(s.seconds_attitude);
    att["seconds_per_seed"] = over_seeds(per_seed).to_json();
    if (!datasets.empty()) att["main"] = {{"dataset", datasets.back()}};
    nlohmann::json by = nlohmann::json::object();
    for (const std::string& d : datasets)
      for (const std::string& v : attitude_variants) {
        nlohmann::json st = nlohmann::json::object();
        for (const auto& [k, x] : attitude_statistics(d, v)) st[k] = x.to_json();
        by[d][v] = st;
      }
    att["by_dataset"] = by;
  }
  j["attitude"] = att;
  return j;
}

std::string ExperimentResult::to_text() const {
  std::string s = fmt::format(
      "experiment {}: fit on {}, N = {}, epsilon = {} px, {} frames, {} seeds, {:.1f} s\n",
      experiment, fit_preset, samples, epsilon_px, frames, seeds.size(), seconds);
  s += "mean ± std over seeds; 'corrected' = the points the method corrected, 'all' = every "
       "matched point (uncorrected ones unchanged)\n";
  s += fmt::format("{:<11} {:<14} {:>6} {:>17} {:>17} {:>17} {:>17} {:>15} {:>15}\n", "data set",
                   "method", "traj", "RMS before px", "RMS after px", "all before px",
                   "all after px", "fraction corr.", "paper metric a");
  for (const std::string& d : datasets) {
    for (const std::string& m : methods) {
      std::map<std::string, StatisticOverSeeds> st;
      for (auto& [k, v] : statistics(d, m)) st[k] = v;
      auto pm = [](const StatisticOverSeeds& v, int digits) {
        return fmt::format("{:.{}f} ± {:.{}f}", v.mean, digits, v.std, digits);
      };
      s += fmt::format("{:<11} {:<14} {:>6.1f} {:>17} {:>17} {:>17} {:>17} {:>15} {:>15}\n", d, m,
                       st["trajectories"].mean, pm(st["rms_before_px"], 4),
                       pm(st["rms_after_px"], 4), pm(st["rms_all_before_px"], 4),
                       pm(st["rms_all_after_px"], 4), pm(st["fraction_corrected"], 4),
                       pm(st["paper_metric_after_px2"], 5));
    }
  }
  if (!attitude) return s + "attitude: not compared (--no-attitude)\n";
  std::vector<double> per_seed;
  for (const SeedRun& sr : seeds) per_seed.push_back(sr.seconds_attitude);
  const StatisticOverSeeds att_s = over_seeds(per_seed);
  s += fmt::format(
      "\nattitude before vs after correction (the paper's Tables 6-7): mean ± std over seeds; "
      "stars identified once per data set, every row re-estimated from the SAME matched stars "
      "and weights, so only the point positions differ; a method moves only the points it "
      "corrected (the others stay as measured); arcsec; change = this row − uncorrected, "
      "paired per seed; md = median over frames; better = fraction of frames with a smaller "
      "error than uncorrected; database built {} time(s) in {:.2f} s, {:.2f} ± {:.2f} s per "
      "seed\n",
      attitude_database_builds, seconds_attitude_database, att_s.mean, att_s.std);
  s += fmt::format(
      "{:<11} {:<15} {:>6} {:>6} {:>20} {:>15} {:>15} {:>15} {:>8} {:>8} {:>16} {:>16} {:>6}\n",
      "data set", "points", "solved", "moved", "mean|dq| (Table 7)", "total RMS", "cross RMS",
      "roll RMS", "cross md", "roll md", "cross change", "roll change", "better");
  for (const std::string& d : datasets) {
    for (const std::string& v : attitude_variants) {
      std::map<std::string, StatisticOverSeeds> st;
      for (auto& [k, x] : attitude_statistics(d, v)) st[k] = x;
      auto pm = [](const StatisticOverSeeds& x, int digits) {
        return fmt::format("{:.{}f} ± {:.{}f}", x.mean, digits, x.std, digits);
      };
      const bool is_before = v == kUncorrectedVariant;
      s += fmt::format(
          "{:<11} {:<15} {:>6.4f} {:>6.3f} {:>20} {:>15} {:>15} {:>15} {:>8.3f} {:>8.3f} {:>16} "
          "{:>16} {:>6}\n",
          d, v, st["fraction_solved"].mean, st["fraction_stars_moved"].mean,
          fmt::format("{:.2e} ± {:.1e}", st["mean_abs_q"].mean, st["mean_abs_q"].std),
          pm(st["total_rms_arcsec"], 3), pm(st["cross_rms_arcsec"], 3),
          pm(st["roll_rms_arcsec"], 3), st["cross_median_arcsec"].mean,
          st["roll_median_arcsec"].mean,
          is_before ? std::string("-") : pm(st["cross_rms_change_arcsec"], 3),
          is_before ? std::string("-") : pm(st["roll_rms_change_arcsec"], 3),
          is_before ? std::string("-")
                    : fmt::format("{:.3f}", st["fraction_frames_improved"].mean));
    }
    std::map<std::string, StatisticOverSeeds> b;
    for (auto& [k, x] : attitude_statistics(d, kUncorrectedVariant)) b[k] = x;
    auto pm = [](const StatisticOverSeeds& x, int digits) {
      return fmt::format("{:.{}f} ± {:.{}f}", x.mean, digits, x.std, digits);
    };
    s += fmt::format(
        "{:<11} uncorrected: predicted by the covariance cross {:.3f}, roll {:.3f} arcsec RMS "
        "(measured / predicted {}, {} over seeds; the weights' sigma RMS {:.4f} px, the matched "
        "stars' error RMS {:.4f} px)\n",
        d, b["predicted_cross_rms_arcsec"].mean, b["predicted_roll_rms_arcsec"].mean,
        pm(b["cross_over_predicted"], 3), pm(b["roll_over_predicted"], 3),
        b["star_sigma_rms_px"].mean, b["star_error_rms_px"].mean);
    s += fmt::format(
        "{:<11} uncorrected: a-posteriori (reduced chi2 {:.2f}) cross {:.3f}, roll {:.3f} "
        "arcsec RMS (measured / predicted {}, {})\n",
        d, b["reduced_chi2_mean"].mean, b["posterior_cross_rms_arcsec"].mean,
        b["posterior_roll_rms_arcsec"].mean, pm(b["cross_over_posterior"], 3),
        pm(b["roll_over_posterior"], 3));
    s += fmt::format("{:<11} matched stars' position error, px (RMS; common shift per frame RMS):",
                     d);
    for (const std::string& v : attitude_variants) {
      std::map<std::string, StatisticOverSeeds> st;
      for (auto& [k, x] : attitude_statistics(d, v)) st[k] = x;
      s += fmt::format(" {} {:.4f}; {:.4f}", v, st["star_error_rms_px"].mean,
                       st["star_error_common_rms_px"].mean);
      if (v != attitude_variants.back()) s += " |";
    }
    s += "\n";
  }
  return s;
}

ExperimentResult run_experiment(const std::string& experiment, const std::string& fit_preset,
                                const std::vector<std::string>& correct_presets, int samples,
                                double epsilon_px, const ExperimentOptions& o) {
  check_options(o);
  const auto t0 = std::chrono::steady_clock::now();
  ExperimentResult r;
  r.experiment = experiment;
  r.fit_preset = fit_preset;
  r.datasets = correct_presets;
  r.samples = samples;
  r.epsilon_px = epsilon_px;
  const int min_points = o.min_fit_points > 0 ? o.min_fit_points : samples;
  std::unique_ptr<AttitudeDatabaseCache> attitude_cache;
  if (o.attitude.enabled) attitude_cache = std::make_unique<AttitudeDatabaseCache>(o.attitude);
  r.attitude = o.attitude.enabled;
  for (int k = 0; k < o.seeds; ++k) {
    const std::uint64_t seed = o.first_seed + static_cast<std::uint64_t>(k);
    const std::vector<CorrectionMethod> methods =
        o.methods.empty()
            ? default_methods(samples, epsilon_px, seed, scenario_for(fit_preset, seed, o))
            : o.methods;
    if (r.methods.empty()) {
      for (const CorrectionMethod& m : methods) r.methods.push_back(m.name);
      if (r.attitude) r.attitude_variants = attitude_variants_of(r.methods);
    }
    std::map<std::string, std::shared_ptr<const ChainResult>> chains;
    auto chain_of = [&](const std::string& preset) {
      auto& c = chains[preset];
      if (!c)
        c = std::make_shared<const ChainResult>(run_chain(scenario_for(preset, seed, o), o.chain));
      return c;
    };
    const auto fit_chain = chain_of(fit_preset);
    r.frames = fit_chain->config.imaging.frames;
    std::vector<DatasetInput> datasets;
    double seconds_identify = 0;
    for (const std::string& p : correct_presets) {
      DatasetInput in{p, chain_of(p), nullptr};
      in.stars = identify_stars(*in.chain, attitude_cache.get(), o.attitude);
      if (in.stars) seconds_identify += in.stars->seconds_identify;
      datasets.push_back(std::move(in));
    }
    r.seeds.push_back(evaluate_seed(seed, datasets, *fit_chain, methods, min_points,
                                    o.max_fit_trajectories, o.evaluation));
    r.seeds.back().seconds_attitude += seconds_identify;
    if (o.progress) {
      const MethodOnDataset& m = r.seeds.back().datasets.back().methods.front();
      const CorrectionGroup* g = m.evaluation.group("corrected");
      o.progress(fmt::format(
          "seed {}: {} trajectories (fit on {}), {} corrected, RMS {:.4f} -> {:.4f} px{}", seed,
          fit_chain->trajectories.size(), r.seeds.back().fit_trajectories, g ? g->points : 0,
          g ? g->before.rms_px : kNaN, g ? g->after.rms_px : kNaN,
          m.error.empty() ? std::string() : fmt::format(" ({})", m.error)));
      const DatasetRun& d = r.seeds.back().datasets.back();
      if (d.attitude) {
        std::string line =
            fmt::format("seed {}: attitude {} ({} of {} frames identified, {:.2f} s):", seed,
                        d.name, d.attitude->frames_identified, d.attitude->truth.size(),
                        r.seeds.back().seconds_attitude);
        for (const AttitudeVariant& v : d.attitude->variants)
          line += fmt::format(" {} {:.3f}/{:.3f}", v.name, v.evaluation.cross.rms,
                              v.evaluation.roll.rms);
        o.progress(line + " arcsec RMS cross/roll");
      }
    }
  }
  if (attitude_cache) {
    r.seconds_attitude_database = attitude_cache->seconds_build();
    r.attitude_database_builds = attitude_cache->builds();
  }
  r.seconds = seconds_since(t0);
  return r;
}

ExperimentResult run_paper_experiment(const ExperimentOptions& o) {
  return run_experiment("paper", "paper", {"paper"}, 100, 2.0, o);
}

ExperimentResult run_transfer_experiment(const ExperimentOptions& o) {
  return run_experiment("transfer", "paper-0702", {"paper-0702", "paper-0712"}, 120, 15.0, o);
}

namespace {

// Rows: every point some method corrected; columns per method.
void write_point_table(const ExperimentResult& r, const std::string& dataset,
                       const std::filesystem::path& path) {
  AtomicFile f(path);
  auto& out = f.stream();
  out << "seed,trajectory,frame,time_s,hip,x_true,y_true,x_before,y_before";
  for (const std::string& m : r.methods) {
    out << ",x_after_" << m << ",y_after_" << m << ",dx_" << m << ",dy_" << m << ",status_" << m
        << ",us_per_point_" << m;
  }
  out << "\n";
  for (const SeedRun& s : r.seeds) {
    for (const DatasetRun& d : s.datasets) {
      if (d.name != dataset || d.methods.empty()) continue;
      const std::size_t n = d.methods.front().points.size();
      // Truth of each point, from the first method's evaluation (all methods see the same
      // points in the same order).
      std::vector<const EvaluatedPoint*> ev(n, nullptr);
      for (const EvaluatedPoint& e : d.methods.front().evaluation.evaluated)
        if (e.index < n) ev[e.index] = &e;
      for (std::size_t i = 0; i < n; ++i) {
        bool any = false;
        for (const MethodOnDataset& m : d.methods)
          any = any || (i < m.points.size() && m.points[i].status == CorrectionStatus::kCorrected);
        if (!any) continue;
        const CorrectedPoint& p0 = d.methods.front().points[i];
        const TruthStar* t = ev[i] ? &d.chain->truth[ev[i]->truth] : nullptr;
        out << s.seed << ',' << p0.trajectory << ',' << p0.point.frame << ','
            << csv_num(p0.point.time_s) << ',' << (t ? t->hip : 0) << ','
            << (ev[i] ? csv_num(ev[i]->x_true) : "") << ',' << (ev[i] ? csv_num(ev[i]->y_true) : "")
            << ',' << fmt::format("{:.4f},{:.4f}", p0.point.x, p0.point.y);
        for (const MethodOnDataset& m : d.methods) {
          const CorrectedPoint& p = m.points[i];
          out << ','
              << fmt::format("{:.4f},{:.4f},{:.4f},{:.4f}", p.x_corr, p.y_corr,
                             p.x_corr - p.point.x, p.y_corr - p.point.y)
              << ',' << to_string(p.status) << ',' << csv_num(m.seconds_per_point * 1e6);
        }
        out << "\n";
      }
    }
  }
  f.commit();
}

void write_stats_table(const ExperimentResult& r, const std::filesystem::path& path) {
  AtomicFile f(path);
  auto& out = f.stream();
  out << "seed,dataset,method,group,points,n,rms_before_px,rms_after_px,rms_along_before_px,"
         "rms_along_after_px,rms_across_before_px,rms_across_after_px,mean_before_px,"
         "mean_after_px,mse_before_px2,mse_after_px2,paper_metric_before_px2,"
         "paper_metric_after_px2,diff_rms_x_px,diff_rms_y_px,fit_trajectories,error\n";
  for (const SeedRun& s : r.seeds) {
    for (const DatasetRun& d : s.datasets) {
      for (const MethodOnDataset& m : d.methods) {
        for (const CorrectionGroup& g : m.evaluation.groups) {
          // The paper's Table 5: σx, σy of the correction (after − before) over the group.
          double sx = 0, sy = 0;
          std::size_t n = 0;
          for (const CorrectedPoint& p : m.points) {
            if (g.name != "all" && to_string(p.status) != g.name) continue;
            sx += (p.x_corr - p.point.x) * (p.x_corr - p.point.x);
            sy += (p.y_corr - p.point.y) * (p.y_corr - p.point.y);
            ++n;
          }
          const double dn = n ? static_cast<double>(n) : kNaN;
          out << s.seed << ',' << d.name << ',' << m.method << ',' << g.name << ',' << g.points
              << ',' << g.before.n << ',' << csv_num(g.before.rms_px) << ','
              << csv_num(g.after.rms_px) << ',' << csv_num(g.before.rms_along_px) << ','
              << csv_num(g.after.rms_along_px) << ',' << csv_num(g.before.rms_across_px) << ','
              << csv_num(g.after.rms_across_px) << ',' << csv_num(g.before.mean_px) << ','
              << csv_num(g.after.mean_px) << ',' << csv_num(g.before.mse_px2) << ','
              << csv_num(g.after.mse_px2) << ',' << csv_num(g.before.paper_metric_px2) << ','
              << csv_num(g.after.paper_metric_px2) << ',' << csv_num(std::sqrt(sx / dn)) << ','
              << csv_num(std::sqrt(sy / dn)) << ',' << m.fit_trajectories << ','
              << (m.error.empty() ? std::string() : fmt::format("\"{}\"", m.error.substr(0, 200)))
              << "\n";
        }
      }
    }
  }
  f.commit();
}

// Column prefix of an attitude variant in table6.csv.
std::string attitude_column(const std::string& variant) {
  if (variant == kUncorrectedVariant) return "before";
  if (variant == kTruePositionsVariant) return "from_true_points";
  return "after_" + variant;
}

// The paper's Table 6: true and estimated quaternions per identified frame.
void write_attitude_frames(const ExperimentResult& r, const std::filesystem::path& path) {
  AtomicFile f(path);
  auto& out = f.stream();
  out << "seed,dataset,frame,time_s,matched,q0_true,q1_true,q2_true,q3_true";
  for (const std::string& v : r.attitude_variants) {
    const std::string c = attitude_column(v);
    out << ",q0_" << c << ",q1_" << c << ",q2_" << c << ",q3_" << c << ",err_" << c
        << "_arcsec,cross_" << c << "_arcsec,roll_" << c << "_arcsec";
  }
  out << "\n";
  for (const SeedRun& s : r.seeds) {
    for (const DatasetRun& d : s.datasets) {
      if (!d.attitude || d.attitude->variants.empty()) continue;
      const DatasetAttitude& a = *d.attitude;
      std::map<int, Eigen::Quaterniond> truth;
      for (const TruthAttitude& t : a.truth) truth[t.frame] = t.q;
      std::vector<const AttitudeVariant*> vs;
      for (const std::string& v : r.attitude_variants) vs.push_back(a.variant(v));
      const AttitudeVariant& first = a.variants.front();
      for (std::size_t i = 0; i < first.frames.size(); ++i) {
        const AttitudeRecord& f0 = first.frames[i];
        auto t = truth.find(f0.frame);
        if (t == truth.end()) continue;
        const Eigen::Quaterniond& qt = t->second;
        out << s.seed << ',' << d.name << ',' << f0.frame << ',' << csv_num(f0.time_s) << ','
            << f0.matched
            << fmt::format(",{:.9f},{:.9f},{:.9f},{:.9f}", qt.w(), qt.x(), qt.y(), qt.z());
        for (const AttitudeVariant* v : vs) {
          if (!v || i >= v->frames.size() || !v->frames[i].solved) {
            out << ",,,,,,,";
            continue;
          }
          Eigen::Quaterniond q = v->frames[i].q;
          if (q.coeffs().dot(qt.coeffs()) < 0) q.coeffs() *= -1;  // the truth's sign
          const AttitudeError e = attitude_error(q, qt);
          out << fmt::format(",{:.9f},{:.9f},{:.9f},{:.9f},{:.5f},{:.5f},{:.5f}", q.w(), q.x(),
                             q.y(), q.z(), e.total_arcsec, e.cross_boresight_arcsec, e.roll_arcsec);
        }
        out << "\n";
      }
    }
  }
  f.commit();
}

// The paper's Table 7 over seeds: mean |Δq| per component before / after, per method.
void write_attitude_summary(const ExperimentResult& r, const std::filesystem::path& path) {
  AtomicFile f(path);
  auto& out = f.stream();
  const char* comps[] = {"q0", "q1", "q2", "q3", "q"};
  const char* angles[] = {"total_rms", "cross_rms", "roll_rms"};
  out << "dataset,method,seeds,fraction_solved";
  for (const char* c : comps)
    out << ',' << c << "_before_mean," << c << "_before_std," << c << "_after_mean," << c
        << "_after_std";
  out << ",q_reduction_percent";
  for (const char* a : angles)
    out << ',' << a << "_before_arcsec_mean," << a << "_before_arcsec_std," << a
        << "_after_arcsec_mean," << a << "_after_arcsec_std," << a << "_change_arcsec_mean," << a
        << "_change_arcsec_std";
  out << "\n";
  for (const std::string& d : r.datasets) {
    std::map<std::string, StatisticOverSeeds> b;
    for (auto& [k, x] : r.attitude_statistics(d, kUncorrectedVariant)) b[k] = x;
    for (const std::string& v : r.attitude_variants) {
      if (v == kUncorrectedVariant) continue;
      std::map<std::string, StatisticOverSeeds> a;
      for (auto& [k, x] : r.attitude_statistics(d, v)) a[k] = x;
      out << d << ',' << v << ',' << a["mean_abs_q"].seeds << ','
          << csv_num(a["fraction_solved"].mean);
      for (const char* c : comps) {
        const std::string k = std::string("mean_abs_") + c;
        out << ',' << csv_num(b[k].mean) << ',' << csv_num(b[k].std) << ',' << csv_num(a[k].mean)
            << ',' << csv_num(a[k].std);
      }
      out << ','
          << csv_num(100 * (b["mean_abs_q"].mean - a["mean_abs_q"].mean) / b["mean_abs_q"].mean);
      for (const char* an : angles) {
        const std::string k = std::string(an).substr(0, std::string(an).find('_'));
        const StatisticOverSeeds& bb = b[k + "_rms_arcsec"];
        const StatisticOverSeeds& aa = a[k + "_rms_arcsec"];
        const StatisticOverSeeds& ch = a[k + "_rms_change_arcsec"];
        out << ',' << csv_num(bb.mean) << ',' << csv_num(bb.std) << ',' << csv_num(aa.mean) << ','
            << csv_num(aa.std) << ',' << csv_num(ch.mean) << ',' << csv_num(ch.std);
      }
      out << "\n";
    }
  }
  f.commit();
}

}  // namespace

void write_experiment(const ExperimentResult& r, const std::filesystem::path& dir,
                      const BeforeCommit& before_commit, bool force) {
  AtomicDirectory out(dir, {.force = force, .what = "--out"});
  if (r.experiment == "transfer" && r.datasets.size() == 2) {
    write_point_table(r, r.datasets[0], out.file("table3.csv"));
    write_point_table(r, r.datasets[1], out.file("table4.csv"));
    write_stats_table(r, out.file("table5.csv"));
  } else {
    write_point_table(r, r.datasets.back(), out.file("table1.csv"));
    write_stats_table(r, out.file("table2.csv"));
  }
  if (r.attitude) {
    write_attitude_frames(r, out.file("table6.csv"));
    write_attitude_summary(r, out.file("table7.csv"));
  }
  {
    AtomicFile j(out.file("summary.json"));
    j.stream() << r.summary_json().dump(2) << "\n";
    j.commit();
    AtomicFile m(out.file("report.md"));
    m.stream() << "# startrail experiment " << r.experiment << "\n\n```\n"
               << r.to_text() << "```\n";
    m.commit();
  }
  if (before_commit) before_commit(out.path());
  out.commit();
}

SweepResult run_sweep(const SweepOptions& so) {
  const auto t_run = std::chrono::steady_clock::now();
  SweepResult r;
  r.levels = so.levels;
  if (r.levels.empty()) {
    r.levels = {{"mean_peak 5 dB", SnrReference::kMeanPeak, 5},
                {"mean_peak 15 dB", SnrReference::kMeanPeak, 15},
                {"image_power 5 dB (paper)", SnrReference::kImagePower, 5},
                {"image_power 20 dB", SnrReference::kImagePower, 20},
                {"image_power 40 dB", SnrReference::kImagePower, 40}};
  }
  r.fit_trajectories =
      so.fit_trajectories.empty() ? std::vector<int>{6, 10, 20, 0} : so.fit_trajectories;
  check_options(so.base);
  const int samples = 100;
  const double eps = 2.0;
  const int min_points = so.base.min_fit_points > 0 ? so.base.min_fit_points : samples;
  std::unique_ptr<AttitudeDatabaseCache> attitude_cache;
  if (so.base.attitude.enabled)
    attitude_cache = std::make_unique<AttitudeDatabaseCache>(so.base.attitude);
  r.attitude = so.base.attitude.enabled;
  for (const SweepLevel& level : r.levels) {
    std::vector<ExperimentResult> cells(r.fit_trajectories.size());
    for (std::size_t j = 0; j < cells.size(); ++j) {
      ExperimentResult& c = cells[j];
      c.experiment = fmt::format(
          "{}, J = {}", level.label,
          r.fit_trajectories[j] ? std::to_string(r.fit_trajectories[j]) : std::string("all"));
      c.fit_preset = "paper";
      c.datasets = {"paper"};
      c.samples = samples;
      c.epsilon_px = eps;
      c.attitude = r.attitude;
    }
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < so.base.seeds; ++k) {
      const std::uint64_t seed = so.base.first_seed + static_cast<std::uint64_t>(k);
      ExperimentOptions o = so.base;
      o.configure = [&level, base = so.base.configure](ScenarioConfig& c) {
        if (base) base(c);
        c.noise.mode = NoiseMode::kSnr;
        c.noise.snr_reference = level.reference;
        c.noise.snr_db = level.snr_db;
      };
      const ScenarioConfig scenario = scenario_for("paper", seed, o);
      const auto chain = std::make_shared<const ChainResult>(run_chain(scenario, o.chain));
      // The paper experiment's methods: both ellipsoid variants and the kinematic model.
      const std::vector<CorrectionMethod> methods =
          o.methods.empty() ? default_methods(samples, eps, seed, scenario) : o.methods;
      // The stars of this data set, identified once for all its cells.
      const DatasetInput dataset{"paper", chain,
                                 identify_stars(*chain, attitude_cache.get(), o.attitude)};
      if (dataset.stars) r.seconds_attitude_identify.push_back(dataset.stars->seconds_identify);
      for (std::size_t j = 0; j < cells.size(); ++j) {
        ExperimentResult& c = cells[j];
        if (c.methods.empty()) {
          for (const CorrectionMethod& m : methods) c.methods.push_back(m.name);
          if (c.attitude) c.attitude_variants = attitude_variants_of(c.methods);
        }
        c.frames = chain->config.imaging.frames;
        c.seeds.push_back(evaluate_seed(seed, {dataset}, *chain, methods, min_points,
                                        r.fit_trajectories[j], o.evaluation));
        r.seconds_attitude_estimate += c.seeds.back().seconds_attitude;
        // The tables of a sweep keep statistics only: drop the per-point copies (the
        // attitude has been re-estimated from them).
        for (DatasetRun& d : c.seeds.back().datasets)
          for (MethodOnDataset& m : d.methods) {
            m.points.clear();
            m.points.shrink_to_fit();
            m.evaluation.evaluated.clear();
            m.evaluation.evaluated.shrink_to_fit();
          }
      }
      if (so.base.progress) {
        std::string line = fmt::format("{}: seed {} done ({} trajectories)", level.label, seed,
                                       chain->trajectories.size());
        if (dataset.stars) {
          const DatasetAttitude& a = *cells.front().seeds.back().datasets.front().attitude;
          line += fmt::format("; attitude: {} of {} frames identified ({:.2f} s)",
                              dataset.stars->frames_identified, a.truth.size(),
                              dataset.stars->seconds_identify);
          for (const AttitudeVariant& v : a.variants)
            line += fmt::format(" {} {:.3f}/{:.3f}", v.name, v.evaluation.cross.rms,
                                v.evaluation.roll.rms);
          line += " arcsec RMS cross/roll";
          if (cells.size() > 1) line += " (first J)";
        }
        so.base.progress(line);
      }
    }
    for (ExperimentResult& c : cells) {
      c.seconds = seconds_since(t0);
      r.cells.push_back(std::move(c));
    }
  }
  if (r.attitude) {
    r.attitude_variants =
        r.cells.empty() ? std::vector<std::string>{} : r.cells.front().attitude_variants;
    r.seconds_attitude_database = attitude_cache->seconds_build();
    r.attitude_database_builds = attitude_cache->builds();
  }
  r.seconds = seconds_since(t_run);
  return r;
}

nlohmann::json SweepResult::summary_json() const {
  nlohmann::json cells_j = nlohmann::json::array();
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const SweepLevel& l = levels[i / fit_trajectories.size()];
    const int J = fit_trajectories[i % fit_trajectories.size()];
    nlohmann::json c = {{"level", l.label},
                        {"snr_reference", to_string(l.reference)},
                        {"snr_db", l.snr_db},
                        {"fit_trajectories_max", J},
                        {"seeds", cells[i].seeds.size()}};
    for (const std::string& m : cells[i].methods) {
      nlohmann::json s = nlohmann::json::object();
      for (const auto& [k, v] : cells[i].statistics("paper", m)) s[k] = v.to_json();
      c["methods"][m] = s;
    }
    if (attitude) {
      nlohmann::json a = nlohmann::json::object();
      for (const std::string& v : cells[i].attitude_variants) {
        nlohmann::json s = nlohmann::json::object();
        for (const auto& [k, x] : cells[i].attitude_statistics("paper", v)) s[k] = x.to_json();
        a[v] = s;
      }
      c["attitude"] = a;
    }
    cells_j.push_back(c);
  }
  nlohmann::json att = {{"enabled", attitude}};
  if (attitude) {
    att["variants"] = attitude_variants;
    att["rule"] = std::string(kAttitudeRule) +
                  "; in the sweep the cells of one noise level share its data sets and their "
                  "identification";
    att["database_seconds"] = seconds_attitude_database;
    att["database_builds"] = attitude_database_builds;
    att["identifications"] = seconds_attitude_identify.size();
    att["identify_seconds"] = over_seeds(seconds_attitude_identify).to_json();
    att["estimate_seconds"] = seconds_attitude_estimate;
  }
  return {{"format", "startrail.sweep-summary"},
          {"version", 1},
          {"seconds", seconds},
          {"cells", cells_j},
          {"attitude", att}};
}

std::string SweepResult::to_text() const {
  std::string s =
      "sweep of the paper experiment (N 100, eps 2 px): mean ± std over seeds; helps = RMS of "
      "every matched point after < before\n";
  s += fmt::format("{:<26} {:>4} {:<14} {:>17} {:>17} {:>17} {:>17} {:>8} {:>6}\n", "noise", "J",
                   "method", "corr. before px", "corr. after px", "all before px", "all after px",
                   "fraction", "helps");
  auto label_of = [this](std::size_t i) {
    const SweepLevel& l = levels[i / fit_trajectories.size()];
    const int J = fit_trajectories[i % fit_trajectories.size()];
    return std::make_pair(l.label, J ? std::to_string(J) : std::string("all"));
  };
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const auto [level, J] = label_of(i);
    for (const std::string& m : cells[i].methods) {
      auto st = by_key(cells[i].statistics("paper", m));
      const bool helps = st["rms_all_after_px"].mean < st["rms_all_before_px"].mean;
      s += fmt::format("{:<26} {:>4} {:<14} {:>17} {:>17} {:>17} {:>17} {:>8.4f} {:>6}\n", level, J,
                       m, mean_pm_std(st["rms_before_px"], 4), mean_pm_std(st["rms_after_px"], 4),
                       mean_pm_std(st["rms_all_before_px"], 4),
                       mean_pm_std(st["rms_all_after_px"], 4), st["fraction_corrected"].mean,
                       helps ? "yes" : "no");
    }
  }
  if (!attitude) return s + "attitude: not compared (--no-attitude)\n";
  const StatisticOverSeeds id_s = over_seeds(seconds_attitude_identify);
  s += fmt::format(
      "\nattitude before vs after correction (the paper's Tables 6-7): mean ± std over seeds; "
      "stars identified once per noise level and seed ({} identifications, {:.2f} ± {:.2f} s "
      "each; shared by the J cells), every row re-estimated from the SAME matched stars and "
      "weights ({:.2f} s for all cells), so only the point positions differ; arcsec; change = "
      "this row − uncorrected, paired per seed; better = fraction of frames with a smaller error "
      "than uncorrected; database built {} time(s) in {:.2f} s\n",
      seconds_attitude_identify.size(), id_s.mean, id_s.std, seconds_attitude_estimate,
      attitude_database_builds, seconds_attitude_database);
  s += fmt::format("{:<26} {:>4} {:<15} {:>6} {:>20} {:>17} {:>17} {:>17} {:>17} {:>6}\n", "noise",
                   "J", "points", "solved", "mean|dq| (Table 7)", "cross RMS", "roll RMS",
                   "cross change", "roll change", "better");
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const auto [level, J] = label_of(i);
    for (const std::string& v : cells[i].attitude_variants) {
      auto st = by_key(cells[i].attitude_statistics("paper", v));
      const bool is_before = v == kUncorrectedVariant;
      s +=
          fmt::format("{:<26} {:>4} {:<15} {:>6.4f} {:>20} {:>17} {:>17} {:>17} {:>17} {:>6}\n",
                      level, J, v, st["fraction_solved"].mean,
                      fmt::format("{:.2e} ± {:.1e}", st["mean_abs_q"].mean, st["mean_abs_q"].std),
                      mean_pm_std(st["cross_rms_arcsec"], 3), mean_pm_std(st["roll_rms_arcsec"], 3),
                      is_before ? std::string("-") : mean_pm_std(st["cross_rms_change_arcsec"], 3),
                      is_before ? std::string("-") : mean_pm_std(st["roll_rms_change_arcsec"], 3),
                      is_before ? std::string("-")
                                : fmt::format("{:.3f}", st["fraction_frames_improved"].mean));
    }
  }
  return s;
}

void write_sweep(const SweepResult& r, const std::filesystem::path& dir,
                 const BeforeCommit& before_commit, bool force) {
  AtomicDirectory out(dir, {.force = force, .what = "--out"});
  {
    AtomicFile f(out.file("sweep.csv"));
    auto& o = f.stream();
    o << "level,snr_reference,snr_db,fit_trajectories_max,method,seeds";
    const char* keys[] = {"rms_before_px",          "rms_after_px",       "fraction_corrected",
                          "rms_all_before_px",      "rms_all_after_px",   "paper_metric_before_px2",
                          "paper_metric_after_px2", "rms_along_after_px", "rms_across_after_px",
                          "trajectories",           "fit_trajectories"};
    for (const char* k : keys) o << ',' << k << "_mean," << k << "_std";
    if (r.attitude)
      for (const char* k : kSweepAttitudeKeys) o << ',' << k << "_mean," << k << "_std";
    o << "\n";
    for (std::size_t i = 0; i < r.cells.size(); ++i) {
      const ExperimentResult& c = r.cells[i];
      const SweepLevel& l = r.levels[i / r.fit_trajectories.size()];
      const int J = r.fit_trajectories[i % r.fit_trajectories.size()];
      // Rows: the methods, or with the attitude its variants (uncorrected, the methods,
      // true-positions).
      for (const std::string& m : r.attitude ? c.attitude_variants : c.methods) {
        const bool is_method = std::find(c.methods.begin(), c.methods.end(), m) != c.methods.end();
        const auto st = is_method ? by_key(c.statistics("paper", m))
                                  : std::map<std::string, StatisticOverSeeds>{};
        o << '"' << l.label << "\"," << to_string(l.reference) << ',' << l.snr_db << ',' << J << ','
          << m << ',' << c.seeds.size();
        for (const char* k : keys) {
          auto it = st.find(k);
          if (it == st.end())
            o << ",,";
          else
            o << ',' << csv_num(it->second.mean) << ',' << csv_num(it->second.std);
        }
        if (r.attitude) {
          auto at = by_key(c.attitude_statistics("paper", m));
          for (const char* k : kSweepAttitudeKeys)
            o << ',' << csv_num(at[k].mean) << ',' << csv_num(at[k].std);
        }
        o << "\n";
      }
    }
    f.commit();
    AtomicFile j(out.file("summary.json"));
    j.stream() << r.summary_json().dump(2) << "\n";
    j.commit();
    AtomicFile md(out.file("report.md"));
    md.stream() << "# startrail experiment sweep\n\n```\n" << r.to_text() << "```\n";
    md.commit();
  }
  if (before_commit) before_commit(out.path());
  out.commit();
}

}  // namespace startrail
