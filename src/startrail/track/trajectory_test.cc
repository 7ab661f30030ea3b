#include "startrail/track/trajectory.h"

#include <gtest/gtest.h>

#include <fstream>

#include "startrail/core/error.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("startrail_track_test_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(TrajectoryCsv, RoundTripKeepsEveryField) {
  const fs::path dir = scratch("roundtrip");
  std::vector<Trajectory> in(2);
  in[0].id = 1;
  in[1].id = 7;
  for (int k = 0; k < 3; ++k) {
    StarPoint p;
    p.frame = k;
    p.time_s = 0.1 * k;
    p.x = 10.123456 + k;
    p.y = 20.5;
    p.flux = 1234.5;
    p.peak = 99;
    p.pixels = 12;
    p.sigma_xy = 0.05;
    p.flags = kFlagBlended;
    p.streak_length = 3.5;
    p.streak_angle = 0.25;
    p.hip = 42;
    in[0].points.push_back(p);
    p.x += 100;
    p.hip = 0;
    in[1].points.push_back(p);
  }
  write_trajectories(dir / "t.csv", in);
  const auto out = read_trajectories(dir / "t.csv");
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].id, 1);
  EXPECT_EQ(out[1].id, 7);
  ASSERT_EQ(out[1].points.size(), 3u);
  const StarPoint& a = in[1].points[2];
  const StarPoint& b = out[1].points[2];
  EXPECT_EQ(b.frame, 2);
  EXPECT_EQ(b.time_s, a.time_s);  // written exactly
  EXPECT_NEAR(b.x, a.x, 1e-6);
  EXPECT_NEAR(b.y, a.y, 1e-6);
  EXPECT_NEAR(b.flux, a.flux, 1e-3);
  EXPECT_EQ(b.pixels, 12);
  EXPECT_EQ(b.flags, static_cast<std::uint32_t>(kFlagBlended));
  EXPECT_NEAR(b.streak_angle, 0.25, 1e-6);
  EXPECT_EQ(out[0].points[0].hip, 42);
  EXPECT_EQ(out[0].span(), 3);
}

TEST(TrajectoryCsv, MinimalColumnsAndUnsortedRows) {
  const fs::path dir = scratch("minimal");
  write_text(dir / "t.csv", "trajectory,frame,time_s,x,y\n2,5,0.5,1,1\n1,3,0.3,2,2\n2,4,0.4,3,3\n");
  const auto t = read_trajectories(dir / "t.csv");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].id, 1);
  ASSERT_EQ(t[1].points.size(), 2u);
  EXPECT_EQ(t[1].points[0].frame, 4);
  EXPECT_EQ(t[1].points[1].frame, 5);
  EXPECT_EQ(t[1].span(), 2);
}

TEST(TrajectoryCsv, BadInputNamesFileAndLine) {
  const fs::path dir = scratch("bad");
  auto message = [&](const std::string& text) -> std::string {
    write_text(dir / "b.csv", text);
    try {
      read_trajectories(dir / "b.csv");
    } catch (const Error& e) {
      return e.what();
    }
    return "no error";
  };
  EXPECT_NE(message("trajectory,frame,time_s,x,y\n1,0,0,1,nan\n").find("b.csv:2"),
            std::string::npos);
  EXPECT_NE(message("trajectory,frame,time_s,x,y\n1,0,0,1,2\n1,0,0.1,1,2\n").find("b.csv:3"),
            std::string::npos);
  EXPECT_NE(message("trajectory,frame,time_s,x,y\n1,0,0.5,1,2\n1,1,0.1,1,2\n").find("time_s"),
            std::string::npos);
  // The same point under two trajectory ids (line 3 repeats line 2).
  const std::string twice = message("trajectory,frame,time_s,x,y\n1,0,0,1,2\n2,0,0,1,2\n");
  EXPECT_NE(twice.find("b.csv:3"), std::string::npos) << twice;
  EXPECT_NE(twice.find("trajectory 1 (line 2)"), std::string::npos) << twice;
  EXPECT_NE(message("trajectory,frame,time_s,x,y\n0,0,0,1,2\n").find("trajectory"),
            std::string::npos);
  EXPECT_NE(message("trajectory,frame,x,y\n1,0,1,2\n").find("time_s"), std::string::npos);
  EXPECT_NE(message("").find("empty"), std::string::npos);
  // Nothing is written when the target folder is missing.
  EXPECT_THROW(write_trajectories(dir / "missing" / "t.csv", {}), Error);
}

}  // namespace
}  // namespace startrail
