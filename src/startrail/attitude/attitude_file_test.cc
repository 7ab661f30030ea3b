#include "startrail/attitude/attitude_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "startrail/core/csv.h"

namespace startrail {
namespace {

std::filesystem::path temp_file(const char* name) {
  return std::filesystem::temp_directory_path() / name;
}

// A solved frame with a refined camera and screening counts, and an unsolved one: the refined
// camera and the counts come back from the file as written, and `reason` stays the last column.
TEST(AttitudeFile, RefinedCameraAndDropCountsRoundTrip) {
  FrameSolution s;
  s.frame = 3;
  s.time_s = 0.75;
  s.solved = true;
  s.mode = SolveMode::kTracking;
  s.q = Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5);
  s.matched = 41;
  s.camera.cx = 523.25;
  s.camera.cy = 503.125;
  s.camera.k1 = -0.0987;
  s.camera.k3 = 0.0125;
  s.camera.p1 = 2.5e-4;
  s.camera.p2 = -1.25e-4;
  s.camera.focal_length_mm = 2886.5 * s.camera.pixel_pitch_mm;
  s.focal_px = s.camera.focal_px();
  s.camera_refined = parse_camera_parameters("focal+center+k1+tangential");
  s.dropped_unresolved = 2;
  s.dropped_flagged = 1;
  s.dropped_outliers = 3;
  s.mirrored = true;
  FrameSolution u;
  u.frame = 4;
  u.reason = "too few stars, really";
  const auto path = temp_file("startrail_attitude_file_test.csv");
  write_attitude_csv(path, {s, u});

  const CsvTable t = CsvTable::read(path);
  EXPECT_EQ(t.column("reason"), t.header().size() - 1);
  EXPECT_EQ(t.text(0, t.column("camera_refined")), "focal+center+k1+tangential");
  // k3, p1, p2 come after k2, then mirrored, before reason (added columns; the former order
  // is kept).
  EXPECT_EQ(t.column("k3"), t.column("k2") + 1);
  EXPECT_EQ(t.column("p2"), t.column("mirrored") - 1);
  EXPECT_EQ(t.column("mirrored"), t.column("reason") - 1);
  EXPECT_EQ(t.integer(0, t.column("mirrored")), 1);
  EXPECT_EQ(t.integer(1, t.column("mirrored")), 0);
  EXPECT_EQ(t.text(1, t.column("camera_refined")), "none");
  EXPECT_EQ(t.integer(0, t.column("dropped_unresolved")), 2);
  EXPECT_EQ(t.integer(0, t.column("dropped_flagged")), 1);
  EXPECT_EQ(t.integer(0, t.column("dropped_outliers")), 3);
  EXPECT_EQ(t.text(1, t.column("reason")), "too few stars; really");

  const std::vector<AttitudeRecord> back = read_attitude_csv(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_TRUE(back[0].solved);
  EXPECT_EQ(back[0].camera_refined, "focal+center+k1+tangential");
  EXPECT_DOUBLE_EQ(back[0].cx_px, 523.25);
  EXPECT_DOUBLE_EQ(back[0].cy_px, 503.125);
  EXPECT_DOUBLE_EQ(back[0].k1, -0.0987);
  EXPECT_DOUBLE_EQ(back[0].k3, 0.0125);
  EXPECT_DOUBLE_EQ(back[0].p1, 2.5e-4);
  EXPECT_DOUBLE_EQ(back[0].p2, -1.25e-4);
  EXPECT_NEAR(back[0].focal_px, 2886.5, 1e-4);  // written with 4 decimals
  EXPECT_LT(back[0].q.angularDistance(s.q), 1e-12);
  EXPECT_TRUE(back[0].mirrored);
  EXPECT_FALSE(back[1].solved);
  EXPECT_FALSE(back[1].mirrored);
  std::filesystem::remove(path);
}

// A file of the former layout (no camera or dropped_* columns) still reads: those fields
// default.
TEST(AttitudeFile, ReadsTheFormerColumns) {
  const auto path = temp_file("startrail_attitude_file_old.csv");
  {
    std::ofstream out(path);
    out << "frame,time_s,q0,q1,q2,q3,matched,status,residual_arcsec,mode,sigma_cross_arcsec,"
           "sigma_roll_arcsec,focal_px,false_match_bound,points,time_ms,sigma_cross_post_arcsec,"
           "sigma_roll_post_arcsec,reduced_chi2,reason\n"
           "0,0,1,0,0,0,30,solved,2.5,lost_in_space,0.2,1.1,2886.7,1e-50,32,0.2,0.21,1.2,1.1,\n";
  }
  const std::vector<AttitudeRecord> back = read_attitude_csv(path);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(back[0].solved);
  EXPECT_EQ(back[0].matched, 30);
  EXPECT_EQ(back[0].camera_refined, "");
  EXPECT_EQ(back[0].cx_px, 0);
  EXPECT_DOUBLE_EQ(back[0].focal_px, 2886.7);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace startrail
