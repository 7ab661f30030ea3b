#include "startrail/core/atomic_output.h"

#include <gtest/gtest.h>

#include <fstream>

#include "startrail/core/error.h"
#include "startrail/core/parallel.h"
#include "startrail/core/random.h"
#include "startrail/core/star_point.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  fs::path p = fs::temp_directory_path() / ("startrail_core_test_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

TEST(AtomicFile, NothingAppearsWithoutCommit) {
  fs::path dir = scratch("file");
  {
    AtomicFile f(dir / "out.csv");
    f.stream() << "partial";
  }
  EXPECT_TRUE(fs::is_empty(dir));
  {
    AtomicFile f(dir / "out.csv");
    f.stream() << "whole\n";
    f.commit();
  }
  std::ifstream in(dir / "out.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "whole");
  EXPECT_THROW(AtomicFile(dir / "missing" / "x.csv"), Error);
}

TEST(AtomicDirectory, ReplacesOnlyOnCommit) {
  fs::path dir = scratch("dir");
  fs::path target = dir / "set";
  fs::create_directories(target);
  std::ofstream(target / "old.txt") << "old";
  {
    AtomicDirectory d(target);
    std::ofstream(d.file("new.txt")) << "new";
  }
  EXPECT_TRUE(fs::exists(target / "old.txt"));
  {
    AtomicDirectory d(target);
    std::ofstream(d.file("new.txt")) << "new";
    d.commit();
  }
  EXPECT_FALSE(fs::exists(target / "old.txt"));
  EXPECT_TRUE(fs::exists(target / "new.txt"));
  std::size_t entries = 0;
  for ([[maybe_unused]] auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1u);  // no temporaries left behind
}

TEST(StarPoints, CsvRoundTrip) {
  fs::path dir = scratch("points");
  std::vector<StarPoint> pts(2);
  pts[0].frame = 3;
  pts[0].time_s = 0.75;
  pts[0].x = 12.345678;
  pts[0].y = 1000.5;
  pts[0].flux = 1234.5;
  pts[0].flags = kFlagSaturated | kFlagEdge;
  pts[0].streak_angle = 0.5;
  pts[1].hip = 91262;
  write_star_points(dir / "p.csv", pts);
  auto back = read_star_points(dir / "p.csv");
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].frame, 3);
  EXPECT_DOUBLE_EQ(back[0].time_s, 0.75);
  EXPECT_NEAR(back[0].x, 12.345678, 1e-9);
  EXPECT_EQ(back[0].flags, kFlagSaturated | kFlagEdge);
  EXPECT_NEAR(back[0].streak_angle, 0.5, 1e-6);
  EXPECT_EQ(back[1].hip, 91262);
  std::ofstream(dir / "bad.csv") << "frame,time_s,x,y\n0,0,1,nan\n";
  EXPECT_THROW(read_star_points(dir / "bad.csv"), Error);
  std::ofstream(dir / "neg.csv") << "frame,time_s,x,y\n-1,0,1,1\n";
  EXPECT_THROW(read_star_points(dir / "neg.csv"), Error);
}

TEST(Parallel, EveryIndexOnceAndErrorsPropagate) {
  std::vector<int> hits(1000, 0);
  parallel_for(
      hits.size(), [&](std::size_t i) { hits[i]++; }, 4);
  for (int h : hits) EXPECT_EQ(h, 1);
  EXPECT_THROW(parallel_for(
                   10,
                   [](std::size_t i) {
                     if (i == 7) throw Error("seven");
                   },
                   3),
               Error);
}

TEST(Random, StreamsAreReproducibleAndDistinct) {
  auto a = make_rng(42, 1), b = make_rng(42, 1), c = make_rng(42, 2), d = make_rng(43, 1);
  auto va = a();
  EXPECT_EQ(va, b());
  EXPECT_NE(va, c());
  EXPECT_NE(va, d());
}

}  // namespace
}  // namespace startrail
