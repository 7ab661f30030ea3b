#include "startrail/report/report_builder.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "startrail/core/error.h"
#include "startrail/core/star_point.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/image/image_io.h"
#include "startrail/report/model_file.h"
#include "startrail/report/svg_check.h"
#include "startrail/report/svg_plot.h"
#include "startrail/track/trajectory.h"

namespace startrail::report {
namespace {
namespace fs = std::filesystem;

constexpr double kArcsec = M_PI / 180.0 / 3600.0;

void write_text(const fs::path& p, const std::string& s) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << s;
}

// A results folder with known errors: two stars over 10 frames of a 256 × 256 sensor.
// Measured points are off the mid-exposure truth by (0.3, 0) and (0, −0.4) px, corrected
// ones by (0.1, 0) and (0, 0.1); the attitude from measured points is 10″ off about the
// sensor x axis (cross-boresight), from corrected points 2″; the rate is 1e-6 rad/s off in x.
class ReportFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("startrail_report_test_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "simulated");
  }
  void TearDown() override { fs::remove_all(dir_); }

  static double true_x(int star, int f) { return star == 0 ? 50.0 + 5.0 * f : 200.0 - 3.0 * f; }
  static double true_y(int star, int f) { return star == 0 ? 60.0 + 1.0 * f : 180.0 + 4.0 * f; }

  void write_all() {
    write_text(dir_ / "simulated/scenario.json", R"({"camera": {"width": 256, "height": 256}})");
    std::string truth = "frame,hip,vmag,x_mid,y_mid,x_avg,y_avg,photons\n";
    std::string frames = "frame,time_s,q0,q1,q2,q3,wx,wy,wz\n";
    std::vector<StarPoint> points;
    std::vector<Trajectory> tracks(2);
    std::vector<CorrectedPoint> corrected;
    std::string att_before = "frame,time_s,q0,q1,q2,q3,matched,status\n", att_after = att_before;
    std::string rates = "frame,time_s,wx,wy,wz\n";
    for (int f = 0; f < 10; ++f) {
      const Eigen::Quaterniond q(
          Eigen::AngleAxisd(0.01 * f, Eigen::Vector3d(0.3, 0.5, 0.8).normalized()));
      frames +=
          fmt::format("{},{},{},{},{},{},0.001,0.002,0.003\n", f, f, q.w(), q.x(), q.y(), q.z());
      rates += fmt::format("{},{},{},0.002,0.003\n", f, f, 0.001 + 1e-6);
      // Estimated = small rotation about sensor x after the truth: boresight moves by the angle.
      auto off = [&](double arcsec) {
        const Eigen::Quaterniond e(Eigen::AngleAxisd(arcsec * kArcsec, Eigen::Vector3d::UnitX()));
        const Eigen::Quaterniond est = e * q;
        return fmt::format("{},{},{:.17g},{:.17g},{:.17g},{:.17g},2,ok\n", f, f, est.w(), est.x(),
                           est.y(), est.z());
      };
      att_before += off(10.0);
      att_after += off(2.0);
      for (int s = 0; s < 2; ++s) {
        truth += fmt::format("{},{},{},{},{},{},{},1000\n", f, 100 + s, 3.0 + s, true_x(s, f),
                             true_y(s, f), true_x(s, f), true_y(s, f));
        StarPoint p;
        p.frame = f;
        p.time_s = f;
        p.x = true_x(s, f) + (s == 0 ? 0.3 : 0.0);
        p.y = true_y(s, f) + (s == 0 ? 0.0 : -0.4);
        p.peak = 500;
        p.pixels = 9;
        if (s == 1 && f == 3) p.flags = kFlagBlended;
        points.push_back(p);
        tracks[static_cast<std::size_t>(s)].id = s + 1;
        tracks[static_cast<std::size_t>(s)].points.push_back(p);
        CorrectedPoint c;
        c.trajectory = s + 1;
        c.point = p;
        c.x_corr = true_x(s, f) + (s == 0 ? 0.1 : 0.0);
        c.y_corr = true_y(s, f) + (s == 0 ? 0.0 : 0.1);
        c.status = CorrectionStatus::kCorrected;
        corrected.push_back(c);
      }
    }
    // One frame (frame 0) with the two stars on a flat sky, for the star map.
    Image frame0(256, 256, 1000.0f);
    for (int s = 0; s < 2; ++s) {
      for (int dy = -2; dy <= 2; ++dy) {
        for (int dx = -2; dx <= 2; ++dx) {
          frame0.at(static_cast<int>(true_x(s, 0)) + dx, static_cast<int>(true_y(s, 0)) + dy) +=
              static_cast<float>(3000.0 * std::exp(-0.5 * (dx * dx + dy * dy)));
        }
      }
    }
    write_fits_u16(dir_ / "simulated/frame_000000.fits", frame0);
    write_text(dir_ / "simulated/truth_stars.csv", truth);
    write_text(dir_ / "simulated/truth_frames.csv", frames);
    write_star_points(dir_ / "points.csv", points);
    write_trajectories(dir_ / "tracks.csv", tracks);
    write_corrected_points(dir_ / "corrected_ellipsoid.csv", corrected);
    write_text(dir_ / "attitude.csv", att_before);
    write_text(dir_ / "attitude_ellipsoid.csv", att_after);
    write_text(dir_ / "rates.csv", rates);
    write_text(dir_ / "metrics.json",
               R"({"format": "startrail.demo-metrics", "version": 1, "preset": "test",
                   "frames": 10, "seed": 7, "seconds": {"simulate": 1.5, "extract": 0.5}})");
    // Surfaces: κ_c(x, y) = c + 0.01·x (only p and l set); representative points on them.
    std::string surfaces, trajs;
    for (int c = 0; c < 6; ++c) {
      surfaces += fmt::format("{}[0, 0, 0, 0.01, 0, {}]", c ? ", " : "", c);
    }
    write_text(dir_ / "model.json",
               fmt::format(R"({{"format": "startrail.ellipsoid-model", "version": 1,
                  "surfaces": [{}],
                  "trajectories": [
                    {{"id": 1, "x_rep": 70, "y_rep": 64, "coefficients": [0.7, 1.7, 2.7, 3.7, 4.7, 5.7]}},
                    {{"id": 2, "x_rep": 185, "y_rep": 200, "coefficients": [1.85, 2.85, 3.85, 4.85, 5.85, 6.85]}}]}})",
                           surfaces));
    write_text(dir_ / "summary.json", R"({"format": "startrail.experiment-summary", "version": 1,
      "levels": [
        {"snr_db": 5, "rms_before_px": {"mean": 0.9, "std": 0.1}, "rms_after_px": {"mean": 0.5, "std": 0.05}, "fraction_corrected": {"mean": 0.8, "std": 0.02}},
        {"snr_db": 20, "rms_before_px": {"mean": 0.3, "std": 0.03}, "rms_after_px": {"mean": 0.2, "std": 0.02}, "fraction_corrected": {"mean": 0.95, "std": 0.01}}]})");
  }

  const Section* find(const ReportResult& r, const std::string& id) {
    for (const Section& s : r.page.sections) {
      if (s.id == id) return &s;
    }
    return nullptr;
  }
  static std::string cell(const Section& s, std::size_t table, const std::string& row,
                          std::size_t col) {
    for (const auto& r : s.tables.at(table).rows) {
      if (!r.empty() && r[0] == row) return r.at(col);
    }
    return "(no row " + row + ")";
  }

  fs::path dir_;
};

TEST_F(ReportFolder, EverySectionAppearsWithItsNumbersWhenAllFilesArePresent) {
  write_all();
  const ReportResult r = build_report(dir_);
  EXPECT_TRUE(r.missing.empty()) << r.missing.front();
  for (const Section& s : r.page.sections) {
    EXPECT_TRUE(s.shown()) << s.id << ": " << s.problem;
    for (const Figure& f : s.figures) EXPECT_EQ(check_svg(f.svg), "") << s.id;
  }
  // Errors: before √((0.3² + 0.4²) / 2) = 0.3536 px, after 0.1 px.
  const Section* e = find(r, "errors-ellipsoid");
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(cell(*e, 0, "RMS distance", 1), "0.3536");
  EXPECT_EQ(cell(*e, 0, "RMS distance", 2), "0.1000");
  EXPECT_EQ(cell(*e, 0, "RMS x", 1), "0.2121");
  EXPECT_EQ(cell(*e, 0, "fraction corrected", 2), "1.000");
  // Attitude: 10″ then 2″ cross-boresight, no roll.
  const Section* a = find(r, "attitude");
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(cell(*a, 0, "before (measured points)", 2), "10.00");
  EXPECT_EQ(cell(*a, 0, "after: ellipsoid", 2), "2.00");
  EXPECT_EQ(cell(*a, 0, "after: ellipsoid", 3), "0.00");
  // Rate: 1e-6 rad/s = 0.206″/s in x.
  const Section* w = find(r, "rate");
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(cell(*w, 0, "x", 2), "0.206");
  EXPECT_EQ(cell(*w, 0, "y", 2), "0.000");
  // Residuals: star 1 moves along (5, 1): its 0.3 px x error is mostly along-track.
  const Section* res = find(r, "residuals");
  ASSERT_NE(res, nullptr);
  EXPECT_EQ(cell(*res, 0, "1", 2), fixed(0.3 * 5 / std::hypot(5.0, 1.0), 4));
  EXPECT_EQ(cell(*res, 0, "1", 3), fixed(0.3 * 1 / std::hypot(5.0, 1.0), 4));
  // Model: representative points lie on the surfaces (κ_c = c + 0.01·x_rep).
  const Section* m = find(r, "model");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->figures.size(), 6u);
  EXPECT_LT(std::abs(std::stod(cell(*m, 0, "a", 7))), 1e-9) << "RMS residual at the points";
  EXPECT_EQ(cell(*m, 0, "a", 4), "0.01") << "p of surface a";
  // Experiments: both levels in the table.
  const Section* x = find(r, "experiments");
  ASSERT_NE(x, nullptr);
  EXPECT_EQ(x->tables.at(0).rows.size(), 6u) << "2 levels × 3 metrics";
  EXPECT_EQ(x->figures.size(), 3u) << "one plot per headline metric";
  std::string before_20;
  for (const auto& row : x->tables.at(0).rows) {
    if (row[0] == "20.0" && row[2] == "rms_before_px") before_20 = row[3];
  }
  EXPECT_EQ(before_20, "0.3000 ± 0.0300");
  // Star map: frame 0 with its two detections (one blended in frame 3 only).
  const Section* map = find(r, "star-map");
  ASSERT_NE(map, nullptr);
  EXPECT_EQ(cell(*map, 0, "no flag", 1), "2");
  EXPECT_EQ(cell(*map, 0, "true stars in the frame", 1), "2");
  EXPECT_NE(map->figures.at(0).svg.find("data:image/png;base64,"), std::string::npos);
  EXPECT_EQ(r.html.find("nan"), std::string::npos);
}

TEST_F(ReportFolder, KinematicRatesWithSigmaAndMethodsSideBySide) {
  write_all();
  // The kinematic model's rates file: σ = 1e-6 rad/s per axis (the x error is 1σ), frame 9
  // flagged misfit (left out).
  std::string rates =
      "frame,time_s,wx,wy,wz,sigma_wx,sigma_wy,sigma_wz,q0,q1,q2,q3,points,outliers,"
      "chi2_per_dof,misfit\n";
  for (int f = 0; f < 10; ++f) {
    rates += fmt::format("{},{},{},0.002,0.003,1e-6,1e-6,1e-6,1,0,0,0,2,0,1.0,{}\n", f, f,
                         f == 9 ? 0.01 : 0.001 + 1e-6, f == 9 ? 1 : 0);
  }
  write_text(dir_ / "rates.csv", rates);
  // corrected_kinematic.csv: x off by 0.2 px for every point, star 2 in frame 0 not fitted.
  std::vector<CorrectedPoint> kin = read_corrected_points(dir_ / "corrected_ellipsoid.csv");
  for (CorrectedPoint& c : kin) {
    const int star = c.trajectory - 1;
    c.x_corr = true_x(star, c.point.frame) + 0.2;
    c.y_corr = true_y(star, c.point.frame);
    if (star == 1 && c.point.frame == 0) c.status = CorrectionStatus::kNotFitted;
  }
  write_corrected_points(dir_ / "corrected_kinematic.csv", kin);
  const ReportResult r = build_report(dir_);
  const Section* w = find(r, "rate");
  ASSERT_TRUE(w->shown()) << w->problem;
  EXPECT_EQ(cell(*w, 0, "x", 2), "0.206") << "the misfit frame is left out";
  EXPECT_EQ(cell(*w, 0, "x", 3), "0.206") << "median σ = 1e-6 rad/s";
  EXPECT_EQ(cell(*w, 0, "x", 4), "1.00") << "error / σ";
  EXPECT_EQ(cell(*w, 0, "y", 4), "0.00");
  EXPECT_NE(w->tables.at(0).caption.find("9 frames, 1 misfit"), std::string::npos)
      << w->tables.at(0).caption;
  const Section* c = find(r, "methods-compared");
  ASSERT_NE(c, nullptr);
  ASSERT_TRUE(c->shown()) << c->problem;
  EXPECT_EQ(cell(*c, 0, "ellipsoid", 1), "20");
  EXPECT_EQ(cell(*c, 0, "kinematic", 1), "19");
  EXPECT_EQ(cell(*c, 0, "kinematic", 2), "0.2000");
  EXPECT_EQ(cell(*c, 0, "ellipsoid", 5), "0.1000") << "RMS on the 19 common points";
  EXPECT_EQ(cell(*c, 0, "before (measured)", 1), "19");
  for (const Figure& f : c->figures) EXPECT_EQ(check_svg(f.svg), "");
  EXPECT_NE(find(r, "errors-kinematic"), nullptr);
  EXPECT_TRUE(find(r, "model")->wide_figures);
  EXPECT_NE(r.html.find("<div class=\"body wide\">"), std::string::npos);
}

TEST_F(ReportFolder, ReadsTheSweepSummaryAndTheFitsModelFile) {
  write_all();
  // `experiment sweep`: cells per level × J, statistics per method.
  write_text(dir_ / "summary.json", R"({"format": "startrail.sweep-summary", "version": 1,
    "cells": [
      {"level": "image_power 5 dB", "snr_db": 5, "fit_trajectories_max": 6,
       "methods": {"ellipsoid": {"rms_after_px": {"mean": 0.5, "std": 0.1, "seeds": 3}}}},
      {"level": "image_power 20 dB", "snr_db": 20, "fit_trajectories_max": 6,
       "methods": {"ellipsoid": {"rms_after_px": {"mean": 0.2, "std": 0.05, "seeds": 3}}}}]})");
  // `startrail fit`: surfaces_px keyed by coefficient name, no per-trajectory fits.
  std::string px;
  for (const char* n : {"a", "b", "c", "a'", "b'", "c'"}) {
    px += fmt::format(R"({}"{}": {{"k": 0, "m": 0, "n": 0, "p": 0, "q": 0, "l": 1}})",
                      px.empty() ? "" : ", ", n);
  }
  write_text(
      dir_ / "model.json",
      R"({"format": "startrail-ellipsoid-model", "version": 1, "surfaces_px": {)" + px + "}}");
  const ReportResult r = build_report(dir_);
  const Section* x = find(r, "experiments");
  ASSERT_TRUE(x->shown()) << x->problem;
  EXPECT_EQ(cell(*x, 0, "image_power 20 dB", 1), "ellipsoid, J ≤ 6");
  EXPECT_NE(x->figures.at(0).svg.find(">SNR (dB)</text>"), std::string::npos);
  const Section* m = find(r, "model");
  ASSERT_TRUE(m->shown()) << m->problem;
  // The two 10-point trajectories are too short for the display fits (≥ 20 points).
  EXPECT_EQ(m->figures.at(0).svg.find("<circle"), m->figures.at(0).svg.rfind("<circle"))
      << "only the legend's marker";
}

// An `experiment paper` folder: summary.json, table7.csv (per method, over seeds) and
// table6.csv (per frame). Only the experiment sections appear, none saying "missing".
TEST_F(ReportFolder, ExperimentFolderShowsTheAttitudeTablesSixAndSeven) {
  fs::remove_all(dir_ / "simulated");
  write_text(dir_ / "summary.json", R"({"format": "startrail.experiment-summary", "version": 1,
    "experiment": "paper", "rms_before_px": {"mean": 0.03, "std": 0.002}})");
  std::string t7 =
      "dataset,method,seeds,fraction_solved,q_before_mean,q_after_mean,"
      "q_reduction_percent";
  for (const char* w : {"total", "cross", "roll"})
    for (const char* ba : {"before", "after"})
      for (const char* ms : {"mean", "std"}) t7 += fmt::format(",{}_rms_{}_arcsec_{}", w, ba, ms);
  // total before 2.0 ± 0.1″, after 1.5 ± 0.05″ (kinematic) or 12 ± 5″ (ellipsoid).
  t7 += "\npaper,ellipsoid,20,1,2e-6,5e-6,-150,2.0,0.1,12,5,0.3,0.01,2.2,0.5,1.98,0.1,12,5\n";
  t7 +=
      "paper,kinematic,20,1,2e-6,1.7e-6,15,2.0,0.1,1.5,0.05,0.3,0.01,0.28,0.01,1.98,0.1,1.47,"
      "0.05\n";
  write_text(dir_ / "table7.csv", t7);
  std::string t6 =
      "seed,dataset,frame,err_before_arcsec,err_after_ellipsoid_arcsec,"
      "err_after_kinematic_arcsec\n";
  for (int f = 0; f < 5; ++f) t6 += fmt::format("1,paper,{},2,{},1.5\n", f, f == 2 ? 30 : 2);
  t6 += "2,paper,0,9,9,9\n";
  write_text(dir_ / "table6.csv", t6);
  const ReportResult r = build_report(dir_);
  EXPECT_TRUE(r.missing.empty()) << r.missing.front();
  ASSERT_EQ(r.page.sections.size(), 2u);
  EXPECT_EQ(r.page.sections[0].id, "experiments");
  const Section* a = find(r, "experiment-attitude");
  ASSERT_NE(a, nullptr);
  ASSERT_TRUE(a->shown()) << a->problem;
  ASSERT_EQ(a->tables.at(0).rows.size(), 2u);
  EXPECT_EQ(cell(*a, 0, "paper", 1), "ellipsoid");
  EXPECT_EQ(a->tables[0].rows[1][1], "kinematic");
  EXPECT_EQ(a->tables[0].rows[1][6], "15.0");
  EXPECT_EQ(a->tables[0].rows[1][7], "2.000 ± 0.100");
  EXPECT_EQ(a->tables[0].rows[1][8], "1.500 ± 0.050");
  EXPECT_EQ(a->tables[0].rows[0][10], "12.000 ± 5.000") << "roll after, ellipsoid";
  ASSERT_EQ(a->figures.size(), 2u) << "the RMS per method, then one seed's frames";
  for (const Figure& f : a->figures) EXPECT_EQ(check_svg(f.svg), "");
  EXPECT_NE(a->figures[0].svg.find("0 uncorrected, 1 ellipsoid, 2 kinematic"), std::string::npos);
  EXPECT_NE(a->figures[1].svg.find("seed 1"), std::string::npos);
  EXPECT_NE(a->figures[1].svg.find(">kinematic<"), std::string::npos);
  // A table7.csv without its columns: the section says which, the page is still written.
  write_text(dir_ / "table7.csv", "dataset,method\npaper,ellipsoid\n");
  const ReportResult bad = build_report(dir_);
  const Section* b = find(bad, "experiment-attitude");
  ASSERT_NE(b, nullptr);
  EXPECT_FALSE(b->shown());
  EXPECT_NE(b->problem.find("seeds"), std::string::npos) << b->problem;
}

TEST(DisplayFits, RecoverParabolasAndTheRepresentativePoint) {
  Trajectory t;
  t.id = 4;
  for (int i = 0; i < 40; ++i) {
    StarPoint p;
    p.frame = i;
    p.time_s = i;
    p.y = 100.0 + 10.0 * i;
    p.x = 2e-4 * p.y * p.y - 0.3 * p.y + 500.0;  // x(y) exactly
    t.points.push_back(p);
  }
  const auto fits = fit_trajectories_for_display({t});
  ASSERT_EQ(fits.size(), 1u);
  EXPECT_EQ(fits[0].id, 4);
  EXPECT_NEAR(fits[0].coefficients[0], 2e-4, 1e-10);
  EXPECT_NEAR(fits[0].coefficients[1], -0.3, 1e-7);
  EXPECT_NEAR(fits[0].coefficients[2], 500.0, 1e-4);
  EXPECT_GT(fits[0].y_rep, 99.0);
  EXPECT_LT(fits[0].y_rep, 491.0);
}

TEST_F(ReportFolder, PageIsSelfContainedAndDeterministic) {
  write_all();
  const std::string a = build_report(dir_).html;
  EXPECT_EQ(a, build_report(dir_).html);
  EXPECT_EQ(a.find("<script"), std::string::npos);
  EXPECT_EQ(a.find("http://"), a.find("http://www.w3.org/2000/svg"));  // only the namespace
  EXPECT_EQ(a.find("https://"), std::string::npos);
  EXPECT_NE(a.find("Content-Security-Policy"), std::string::npos);
  EXPECT_NE(a.find("name=\"viewport\""), std::string::npos);
}

TEST_F(ReportFolder, EmptyFolderNamesWhatEachSectionNeeds) {
  const ReportResult r = build_report(dir_);
  EXPECT_TRUE(r.shown.empty());
  for (const Section& s : r.page.sections) {
    EXPECT_FALSE(s.missing.empty()) << s.id;
    EXPECT_FALSE(s.commands.empty()) << s.id << ": the command that makes the inputs";
  }
  EXPECT_NE(r.html.find("Not shown: missing <code>model.json</code>"), std::string::npos);
  EXPECT_NE(r.html.find("<code>rates.csv</code>"), std::string::npos);
}

TEST_F(ReportFolder, MalformedFileIsReportedInItsSectionOnly) {
  write_all();
  write_text(dir_ / "model.json", R"({"surfaces": [[0, 0, 0, "x", 0, 0]]})");
  write_text(dir_ / "rates.csv", "frame,time_s,wx,wy,wz\n0,0,nan,0,0\n");
  const ReportResult r = build_report(dir_);
  const Section* m = find(r, "model");
  ASSERT_NE(m, nullptr);
  EXPECT_FALSE(m->shown());
  EXPECT_NE(m->problem.find("model.json"), std::string::npos) << m->problem;
  const Section* w = find(r, "rate");
  EXPECT_NE(w->problem.find("rates.csv"), std::string::npos) << w->problem;
  EXPECT_TRUE(find(r, "attitude")->shown());
  EXPECT_TRUE(find(r, "errors-ellipsoid")->shown());
}

TEST_F(ReportFolder, WritesTheFileAtomicallyAndRefusesANonFolder) {
  write_all();
  const ReportResult r = write_report(dir_, {}, "results");
  std::ifstream in(dir_ / "report.html");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, r.html);
  EXPECT_NE(text.find("startrail report results"), std::string::npos) << "commands use the label";
  EXPECT_THROW(build_report(dir_ / "points.csv"), Error);
}

}  // namespace
}  // namespace startrail::report
