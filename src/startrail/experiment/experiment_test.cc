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

  // Same seeds → same numbers.
  const ExperimentResult again = run_paper_experiment(tiny());
  EXPECT_EQ(again.seeds[1].datasets[0].methods[2].evaluation.to_json().dump(),
            r.seeds[1].datasets[0].methods[2].evaluation.to_json().dump());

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
  std::filesystem::remove_all(dir);
}

TEST(Experiment, BadOptionsAreRefused) {
  ExperimentOptions o = tiny();
  o.seeds = 0;
  EXPECT_THROW(run_paper_experiment(o), Error);
  o = tiny();
  o.methods[0].name = "bad name,";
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
