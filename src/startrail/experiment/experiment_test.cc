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
