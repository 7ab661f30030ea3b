// The experiment pipeline on tiny settings (2 seeds, 25 frames): plumbing, determinism, and
// the evaluation of method columns against the truth. Real runs are `startrail experiment`.
#include "startrail/experiment/experiment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {
namespace {

// Moves every point by (0.5, −0.25) px and calls it corrected.
CorrectionMethod shift_method() {
  CorrectionMethod m;
  m.name = "shift";
  m.description = "test: constant shift";
  m.run = [](const std::vector<Trajectory>&, const std::vector<Trajectory>& tracks) {
    MethodOutcome o;
    o.points = uncorrected_points(tracks, CorrectionStatus::kCorrected);
    for (CorrectedPoint& p : o.points) {
      p.x_corr += 0.5;
      p.y_corr -= 0.25;
    }
    return o;
  };
  return m;
}

CorrectionMethod identity_method() {
  CorrectionMethod m;
  m.name = "identity";
  m.run = [](const std::vector<Trajectory>&, const std::vector<Trajectory>& tracks) {
    MethodOutcome o;
    o.points = uncorrected_points(tracks, CorrectionStatus::kNoCandidate);
    return o;
  };
  return m;
}

ExperimentOptions tiny() {
  ExperimentOptions o;
  o.seeds = 2;
  o.frames = 25;
  o.min_fit_points = 20;
  o.methods = {identity_method(), shift_method()};
  EllipsoidFitOptions fit;
  fit.samples = 20;
  EllipsoidCorrectOptions corr;
  corr.epsilon_px = 2.0;
  o.methods.push_back(ellipsoid_method("ellipsoid", fit, corr));
  o.attitude.max_vmag = 6.0;  // a database quick to build
  o.attitude.pattern_stars_per_fov = 6;
  return o;
}

std::map<std::string, StatisticOverSeeds> stats(const ExperimentResult& r, const std::string& d,
                                                const std::string& m) {
  std::map<std::string, StatisticOverSeeds> s;
  for (auto& [k, v] : r.statistics(d, m)) s[k] = v;
  return s;
}

std::map<std::string, StatisticOverSeeds> attitude_stats(const ExperimentResult& r,
                                                         const std::string& variant) {
  std::map<std::string, StatisticOverSeeds> s;
  for (auto& [k, v] : r.attitude_statistics("paper", variant)) s[k] = v;
  return s;
}

TEST(Experiment, PaperPipelineOnTinySettings) {
  ExperimentResult r;
  try {
    r = run_paper_experiment(tiny());
  } catch (const Error& e) {
    if (std::string(e.what()).find("catalog") != std::string::npos) GTEST_SKIP() << e.what();
    throw;
  }
  ASSERT_EQ(r.seeds.size(), 2u);
  EXPECT_EQ(r.methods, (std::vector<std::string>{"identity", "shift", "ellipsoid"}));
  const DatasetRun& d = r.seeds[0].datasets.at(0);
  EXPECT_GE(d.chain->trajectories.size(), 20u);  // ≈ 45 stars per frame in the paper preset
  ASSERT_EQ(d.methods.size(), 3u);
  // Every method returns one point per tracked point.
  std::size_t tracked = 0;
  for (const Trajectory& t : d.chain->trajectories) tracked += t.size();
  for (const MethodOnDataset& m : d.methods) EXPECT_EQ(m.points.size(), tracked) << m.method;

  // Identity: nothing corrected, "all" unchanged; the shift: errors move by exactly (0.5, −0.25).
  const CorrectionGroup* id_all = d.methods[0].evaluation.group("all");
  ASSERT_NE(id_all, nullptr);
  EXPECT_EQ(d.methods[0].evaluation.fraction_corrected(), 0.0);
  EXPECT_DOUBLE_EQ(id_all->before.rms_px, id_all->after.rms_px);
  EXPECT_LT(id_all->before.rms_px, 0.2);  // extraction at the paper's SNR: a few 0.01 px
  const CorrectionGroup* sh = d.methods[1].evaluation.group("corrected");
  ASSERT_NE(sh, nullptr);
  EXPECT_NEAR(sh->after.mean_dx_px - sh->before.mean_dx_px, 0.5, 1e-9);
  EXPECT_NEAR(sh->after.mean_dy_px - sh->before.mean_dy_px, -0.25, 1e-9);
  EXPECT_NEAR(sh->before.rms_px, id_all->before.rms_px, 1e-12);
  const auto s = stats(r, "paper", "shift");
  EXPECT_NEAR(s.at("fraction_corrected").mean, 1.0, 1e-12);
  EXPECT_EQ(s.at("rms_after_px").seeds, 2);
  EXPECT_GT(s.at("rms_after_px").mean, 0.5);

  // Summary keys the brief asks for, as mean and std over seeds.
  const nlohmann::json j = r.summary_json();
  for (const char* k : {"rms_before_px", "rms_after_px", "fraction_corrected"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_TRUE(j[k].contains("mean") && j[k].contains("std")) << k;
  }
  EXPECT_EQ(j["main"]["method"], "identity");

  // Attitude before / after (Tables 6–7): the uncorrected, every method, the true positions;
  // identity moves nothing (same attitude), the true positions give the true attitude.
  ASSERT_TRUE(r.attitude);
  EXPECT_EQ(r.attitude_variants, (std::vector<std::string>{"uncorrected", "identity", "shift",
                                                           "ellipsoid", "true-positions"}));
  EXPECT_EQ(r.attitude_database_builds, 1);  // once for the run, not per seed
  ASSERT_NE(d.attitude, nullptr);
  EXPECT_EQ(d.attitude->frames_identified, 25);
  const auto a_before = [&] {
    std::map<std::string, StatisticOverSeeds> m;
    for (auto& [k, v] : r.attitude_statistics("paper", "uncorrected")) m[k] = v;
    return m;
  }();
  const auto a_id = [&] {
    std::map<std::string, StatisticOverSeeds> m;
    for (auto& [k, v] : r.attitude_statistics("paper", "identity")) m[k] = v;
    return m;
  }();
  const auto a_true = [&] {
    std::map<std::string, StatisticOverSeeds> m;
    for (auto& [k, v] : r.attitude_statistics("paper", "true-positions")) m[k] = v;
    return m;
  }();
  EXPECT_EQ(a_before.at("fraction_solved").mean, 1.0);
  EXPECT_EQ(a_before.at("cross_rms_arcsec").seeds, 2);
  EXPECT_GT(a_before.at("cross_rms_arcsec").mean, 0.0);
  EXPECT_EQ(a_id.at("cross_rms_arcsec").mean, a_before.at("cross_rms_arcsec").mean);
  EXPECT_EQ(a_id.at("roll_rms_change_arcsec").mean, 0.0);
  EXPECT_EQ(a_id.at("fraction_stars_moved").mean, 0.0);
  EXPECT_LT(a_true.at("total_rms_arcsec").mean, 0.01);
  EXPECT_NEAR(a_true.at("total_rms_change_arcsec").mean, -a_before.at("total_rms_arcsec").mean,
              0.01);
  EXPECT_TRUE(j["attitude"]["enabled"].get<bool>());
  for (const char* k : {"cross_rms_arcsec", "roll_rms_arcsec", "mean_abs_q0", "mean_abs_q3",
                        "fraction_solved", "cross_rms_change_arcsec"})
    EXPECT_TRUE(j["attitude"]["by_dataset"]["paper"]["shift"][k].contains("std")) << k;
  EXPECT_TRUE(j["attitude"]["seconds_per_seed"].contains("mean"));

  // Same seeds → same numbers, with or without the attitude (it only reads the chain).
  ExperimentOptions no_attitude = tiny();
  no_attitude.attitude.enabled = false;
  const ExperimentResult again = run_paper_experiment(no_attitude);
  EXPECT_EQ(again.seeds[1].datasets[0].methods[2].evaluation.to_json().dump(),
            r.seeds[1].datasets[0].methods[2].evaluation.to_json().dump());
  EXPECT_FALSE(again.attitude);
  EXPECT_EQ(again.seeds[0].datasets[0].attitude, nullptr);
  EXPECT_FALSE(again.summary_json()["attitude"]["enabled"].get<bool>());

  // Files: Table 1 (points any method corrected) and Table 2 (statistics).
  const auto dir = std::filesystem::temp_directory_path() / "startrail_experiment_test";
  std::filesystem::remove_all(dir);
  write_experiment(r, dir);
  const CsvTable t1 = CsvTable::read(dir / "table1.csv");
  EXPECT_GE(t1.rows(), tracked);  // the shift corrects every point of both seeds
  for (const char* c : {"x_true", "y_true", "x_before", "x_after_shift", "status_ellipsoid",
                        "us_per_point_ellipsoid"})
    EXPECT_TRUE(t1.has_column(c)) << c;
  const CsvTable t2 = CsvTable::read(dir / "table2.csv");
  EXPECT_TRUE(t2.has_column("paper_metric_after_px2"));
  EXPECT_TRUE(std::filesystem::exists(dir / "summary.json"));
  // Table 6: per seed and identified frame, true and estimated quaternions per variant.
  const CsvTable t6 = CsvTable::read(dir / "table6.csv");
  EXPECT_EQ(t6.rows(), 2u * 25u);
  for (const char* c :
       {"seed", "dataset", "frame", "time_s", "matched", "q0_true", "q3_true", "q0_before",
        "q3_before", "err_before_arcsec", "cross_before_arcsec", "roll_before_arcsec",
        "q0_after_shift", "err_after_ellipsoid_arcsec", "roll_after_identity_arcsec",
        "q2_from_true_points", "err_from_true_points_arcsec"})
    EXPECT_TRUE(t6.has_column(c)) << c;
  const std::size_t c_true = t6.column("err_from_true_points_arcsec");
  for (std::size_t i = 0; i < t6.rows(); ++i) EXPECT_LT(t6.number(i, c_true), 0.01);
  // Table 7: the paper metric per component before / after, per method (and true positions).
  const CsvTable t7 = CsvTable::read(dir / "table7.csv");
  EXPECT_EQ(t7.rows(), 4u);  // identity, shift, ellipsoid, true-positions
  for (const char* c :
       {"dataset", "method", "seeds", "fraction_solved", "q0_before_mean", "q0_before_std",
        "q0_after_mean", "q3_after_std", "q_before_mean", "q_after_mean", "q_reduction_percent",
        "cross_rms_before_arcsec_mean", "cross_rms_after_arcsec_std", "roll_rms_change_arcsec_mean",
        "total_rms_after_arcsec_mean"})
    EXPECT_TRUE(t7.has_column(c)) << c;
  std::filesystem::remove_all(dir);
  // Without the attitude: no Tables 6–7.
  write_experiment(again, dir);
  EXPECT_TRUE(std::filesystem::exists(dir / "table1.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "table6.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir / "table7.csv"));
  std::filesystem::remove_all(dir);
}

// The noise of a sweep level, as run_sweep sets it (for the paper experiment to compare).
void set_level(ScenarioConfig& c, const SweepLevel& l) {
  c.noise.mode = NoiseMode::kSnr;
  c.noise.snr_reference = l.reference;
  c.noise.snr_db = l.snr_db;
}

// The sweep's attitude: one identification per (level, seed), shared by the cells of the
// level; the same code path as the paper experiment (identical numbers for the same seeds,
// noise and J); the true positions give the true attitude; sweep.csv's rows and columns, and
// without the attitude the columns of before.
TEST(Experiment, SweepComparesTheAttitudeWithOneIdentificationPerDataSet) {
  SweepOptions so;
  so.base = tiny();
  so.levels = {{"image_power 5 dB (paper)", SnrReference::kImagePower, 5},
               {"mean_peak 15 dB", SnrReference::kMeanPeak, 15}};
  so.fit_trajectories = {6, 0};
  SweepResult r;
  try {
    r = run_sweep(so);
  } catch (const Error& e) {
    if (std::string(e.what()).find("catalog") != std::string::npos) GTEST_SKIP() << e.what();
    throw;
  }
  const std::vector<std::string> variants = {"uncorrected", "identity", "shift", "ellipsoid",
                                             "true-positions"};
  ASSERT_TRUE(r.attitude);
  EXPECT_EQ(r.attitude_variants, variants);
  EXPECT_EQ(r.attitude_database_builds, 1);
  EXPECT_EQ(r.seconds_attitude_identify.size(), 2u * 2u);  // levels × seeds, not × J
  ASSERT_EQ(r.cells.size(), 4u);
  for (std::size_t level = 0; level < 2; ++level) {
    const ExperimentResult& j6 = r.cells[2 * level];
    const ExperimentResult& all = r.cells[2 * level + 1];
    EXPECT_EQ(j6.attitude_variants, variants);
    for (std::size_t k = 0; k < 2; ++k) {
      const DatasetRun& a = j6.seeds[k].datasets.at(0);
      const DatasetRun& b = all.seeds[k].datasets.at(0);
      ASSERT_NE(a.attitude, nullptr);
      ASSERT_NE(b.attitude, nullptr);
      EXPECT_EQ(a.attitude->stars, b.attitude->stars);  // the same identification object
      EXPECT_EQ(a.attitude->frames_identified, 25);
      // Only the fit differs between the cells: the uncorrected attitudes are the same.
      const AttitudeVariant& ua = *a.attitude->variant(kUncorrectedVariant);
      const AttitudeVariant& ub = *b.attitude->variant(kUncorrectedVariant);
      ASSERT_EQ(ua.frames.size(), ub.frames.size());
      for (std::size_t i = 0; i < ua.frames.size(); ++i)
        EXPECT_EQ(ua.frames[i].q.coeffs(), ub.frames[i].q.coeffs());
    }
    const auto before = attitude_stats(j6, kUncorrectedVariant);
    const auto truth = attitude_stats(j6, kTruePositionsVariant);
    EXPECT_EQ(before.at("fraction_solved").mean, 1.0);
    EXPECT_EQ(before.at("cross_rms_arcsec").seeds, 2);
    EXPECT_GT(before.at("cross_rms_arcsec").mean, 0.05);  // 0.03–0.3 px centroid errors
    EXPECT_LT(truth.at("total_rms_arcsec").mean, 0.01);
    EXPECT_LT(truth.at("total_rms_arcsec").mean, 0.05 * before.at("total_rms_arcsec").mean);
    EXPECT_LT(truth.at("mean_abs_q").mean, 0.05 * before.at("mean_abs_q").mean);
  }
  // Heavier noise (mean_peak 15 dB) gives a larger uncorrected attitude error than the paper's.
  EXPECT_GT(attitude_stats(r.cells[2], kUncorrectedVariant).at("cross_rms_arcsec").mean,
            attitude_stats(r.cells[0], kUncorrectedVariant).at("cross_rms_arcsec").mean);

  // The paper experiment with the same seed, noise and J gives the same numbers in every row
  // (seed 2: the sweep's second).
  ExperimentOptions po = tiny();
  po.seeds = 1;
  po.first_seed = 2;
  const SweepLevel heavy = so.levels[1];
  po.configure = [heavy](ScenarioConfig& c) { set_level(c, heavy); };
  po.max_fit_trajectories = 6;
  const ExperimentResult paper = run_paper_experiment(po);
  const DatasetAttitude& in_paper = *paper.seeds.at(0).datasets.at(0).attitude;
  const DatasetAttitude& in_sweep = *r.cells[2].seeds.at(1).datasets.at(0).attitude;
  ASSERT_EQ(r.cells[2].seeds[1].seed, 2u);
  for (const std::string& v : variants) {
    const auto a = attitude_values(in_sweep, *in_sweep.variant(v));
    const auto b = attitude_values(in_paper, *in_paper.variant(v));
    ASSERT_EQ(a.size(), b.size()) << v;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].first, b[i].first);
      if (std::isnan(b[i].second))
        EXPECT_TRUE(std::isnan(a[i].second)) << v << " " << a[i].first;
      else
        EXPECT_EQ(a[i].second, b[i].second) << v << " " << a[i].first;
    }
  }

  // Files: one row per level × J × attitude variant, the attitude columns after the point ones.
  const auto dir = std::filesystem::temp_directory_path() / "startrail_sweep_test";
  std::filesystem::remove_all(dir);
  write_sweep(r, dir);
  const CsvTable t = CsvTable::read(dir / "sweep.csv");
  EXPECT_EQ(t.rows(), 2u * 2u * variants.size());
  for (const char* c : {"cross_rms_arcsec_mean", "cross_rms_arcsec_std", "roll_rms_arcsec_mean",
                        "cross_mean_arcsec_mean", "roll_mean_arcsec_std", "mean_abs_q0_mean",
                        "mean_abs_q3_std", "mean_abs_q_mean", "fraction_solved_mean",
                        "roll_rms_change_arcsec_mean", "rms_all_after_px_mean"})
    EXPECT_TRUE(t.has_column(c)) << c;
  const std::size_t method = t.column("method"), cross = t.column("cross_rms_arcsec_mean"),
                    rms = t.column("rms_all_after_px_mean"),
                    solved = t.column("fraction_solved_mean");
  for (std::size_t i = 0; i < t.rows(); ++i) {
    EXPECT_EQ(t.text(i, method), variants[i % variants.size()]);
    EXPECT_EQ(t.number(i, solved), 1.0);
    const bool is_method =
        t.text(i, method) != "uncorrected" && t.text(i, method) != "true-positions";
    EXPECT_EQ(t.text(i, rms).empty(), !is_method) << i;  // point statistics: methods only
    if (t.text(i, method) == "true-positions") {
      EXPECT_LT(t.number(i, cross), 0.01);
      EXPECT_LT(t.number(i, cross), 0.05 * t.number(i - variants.size() + 1, cross));
    }
  }
  std::ifstream js(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(js);
  EXPECT_EQ(j["attitude"]["identifications"], 4);
  EXPECT_TRUE(j["cells"][1]["attitude"]["true-positions"]["roll_rms_arcsec"].contains("std"));
  std::ifstream md(dir / "report.md");
  const std::string report((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(report.find("attitude before vs after correction"), std::string::npos);
  std::filesystem::remove_all(dir);

  // Attitude off: the columns and rows of before (no attitude), the same point statistics.
  SweepOptions off = so;
  off.base.attitude.enabled = false;
  off.base.seeds = 1;
  off.levels.resize(1);
  const SweepResult q = run_sweep(off);
  EXPECT_FALSE(q.attitude);
  EXPECT_TRUE(q.seconds_attitude_identify.empty());
  EXPECT_EQ(q.cells[0].seeds[0].datasets[0].attitude, nullptr);
  EXPECT_EQ(q.cells[0].seeds[0].datasets[0].methods[2].evaluation.to_json().dump(),
            r.cells[0].seeds[0].datasets[0].methods[2].evaluation.to_json().dump());
  write_sweep(q, dir);
  std::ifstream csv(dir / "sweep.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header,
            "level,snr_reference,snr_db,fit_trajectories_max,method,seeds,rms_before_px_mean,"
            "rms_before_px_std,rms_after_px_mean,rms_after_px_std,fraction_corrected_mean,"
            "fraction_corrected_std,rms_all_before_px_mean,rms_all_before_px_std,"
            "rms_all_after_px_mean,rms_all_after_px_std,paper_metric_before_px2_mean,"
            "paper_metric_before_px2_std,paper_metric_after_px2_mean,paper_metric_after_px2_std,"
            "rms_along_after_px_mean,rms_along_after_px_std,rms_across_after_px_mean,"
            "rms_across_after_px_std,trajectories_mean,trajectories_std,fit_trajectories_mean,"
            "fit_trajectories_std");
  EXPECT_EQ(CsvTable::read(dir / "sweep.csv").rows(), 1u * 2u * 3u);  // level × J × method
  EXPECT_FALSE(q.summary_json()["attitude"]["enabled"].get<bool>());
  std::filesystem::remove_all(dir);
}

TEST(Experiment, BadOptionsAreRefused) {
  ExperimentOptions o = tiny();
  o.seeds = 0;
  EXPECT_THROW(run_paper_experiment(o), Error);
  o = tiny();
  o.methods[0].name = "bad name,";
  EXPECT_THROW(run_paper_experiment(o), Error);
  o = tiny();
  o.methods[0].name = "true-positions";  // an attitude row's name
  EXPECT_THROW(run_paper_experiment(o), Error);
}

TEST(Experiment, OverSeedsSkipsUndefinedValues) {
  const StatisticOverSeeds s = over_seeds({1.0, NAN, 3.0});
  EXPECT_EQ(s.seeds, 2);
  EXPECT_DOUBLE_EQ(s.mean, 2.0);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(2.0));
  EXPECT_TRUE(std::isnan(over_seeds({NAN}).mean));
}

}  // namespace
}  // namespace startrail
