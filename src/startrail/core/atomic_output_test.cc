#include "startrail/core/atomic_output.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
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
  std::ofstream(target / kOutputMarker) << "";  // an earlier startrail output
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

std::string read_all(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Names in `dir` that look like a temporary (`*.tmp-*`).
std::vector<std::string> temporaries(const fs::path& dir) {
  std::vector<std::string> t;
  for (auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename().string().find(".tmp-") != std::string::npos)
      t.push_back(e.path().string());
  return t;
}

template <typename F>
std::string error_of(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(AtomicFile, RefusesDeviceNodesAndLeavesThemAlone) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const std::string msg = error_of([] { AtomicFile f("/dev/full", "--out"); });
  EXPECT_NE(msg.find("character device"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--out"), std::string::npos) << msg;
  EXPECT_EQ(fs::status("/dev/full").type(), fs::file_type::character);
  EXPECT_THROW(check_output_file("/dev/null"), Error);
}

TEST(AtomicFile, RefusesFifoSocketLikeAndFolder) {
  fs::path dir = scratch("fifo");
  ASSERT_EQ(::mkfifo((dir / "pipe").c_str(), 0644), 0);
  const std::string msg = error_of([&] { AtomicFile f(dir / "pipe"); });
  EXPECT_NE(msg.find("FIFO"), std::string::npos) << msg;
  EXPECT_EQ(fs::status(dir / "pipe").type(), fs::file_type::fifo);
  fs::create_directory(dir / "folder");
  EXPECT_NE(error_of([&] { AtomicFile f(dir / "folder"); }).find("a folder"), std::string::npos);
  EXPECT_TRUE(temporaries(dir).empty());
}

TEST(AtomicFile, WritesThroughASymlinkAndKeepsTheLink) {
  fs::path dir = scratch("symlink");
  fs::create_directory(dir / "data");
  std::ofstream(dir / "data" / "real.csv") << "old\n";
  fs::create_symlink("data/real.csv", dir / "link.csv");
  {
    AtomicFile f(dir / "link.csv");
    EXPECT_EQ(f.target(), dir / "data" / "real.csv");
    f.stream() << "new\n";
    f.commit();
  }
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dir / "link.csv")));
  EXPECT_EQ(read_all(dir / "data" / "real.csv"), "new\n");
  // A dangling link: the file it names is created.
  fs::create_symlink("data/fresh.csv", dir / "dangling.csv");
  {
    AtomicFile f(dir / "dangling.csv");
    f.stream() << "fresh\n";
    f.commit();
  }
  EXPECT_EQ(read_all(dir / "data" / "fresh.csv"), "fresh\n");
  // A link to a device is refused like the device.
  if (fs::exists("/dev/full")) {
    fs::create_symlink("/dev/full", dir / "full");
    EXPECT_NE(error_of([&] { AtomicFile f(dir / "full"); }).find("character device"),
              std::string::npos);
    EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dir / "full")));
  }
  EXPECT_TRUE(temporaries(dir).empty());
}

TEST(AtomicFile, ParentMessagesNameTheRealProblem) {
  fs::path dir = scratch("parent");
  std::ofstream(dir / "afile") << "x";
  std::string msg = error_of([&] { AtomicFile f(dir / "afile" / "p.csv"); });
  EXPECT_NE(msg.find("'" + (dir / "afile").string() + "' is not a folder"), std::string::npos)
      << msg;
  msg = error_of([&] { AtomicFile f(dir / "afile" / "sub" / "p.csv"); });
  EXPECT_NE(msg.find("is not a folder"), std::string::npos) << msg;
  msg = error_of([&] { AtomicFile f(dir / "missing" / "p.csv"); });
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
}

TEST(AtomicFile, StdoutIsStagedAndCopiedOnCommit) {
  testing::internal::CaptureStdout();
  {
    AtomicFile f("-");
    EXPECT_TRUE(f.to_stdout());
    EXPECT_TRUE(fs::exists(f.path()));
    f.stream() << "a,b\n1,2\n";
    f.commit();
    EXPECT_FALSE(fs::exists(f.path()));
  }
  { AtomicFile f("-"); }  // not committed: nothing printed
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "a,b\n1,2\n");
  EXPECT_FALSE(fs::exists("-"));
}

TEST(AtomicFile, RemovesStaleTemporariesOfDeadProcesses) {
  fs::path dir = scratch("stale");
  // A process id that does not run: a child that has exited and been reaped.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  int status = 0;
  ::waitpid(child, &status, 0);
  const std::string dead = std::to_string(child);
  std::ofstream(dir / ("out.csv.tmp-" + dead + "-0")) << "partial";
  fs::create_directories(dir / ("set.tmp-" + dead + "-3") / "inner");
  fs::create_directories(dir / ("set.tmp-" + dead + "-3.tmp-" + dead + "-4"));
  // Alive (this process's parent), another target's, and a look-alike: all kept.
  const std::string alive = std::to_string(::getppid());
  std::ofstream(dir / ("out.csv.tmp-" + alive + "-0")) << "alive";
  std::ofstream(dir / ("other.csv.tmp-" + dead + "-0")) << "not ours";
  std::ofstream(dir / "out.csv.tmp-notes") << "user file";
  {
    AtomicFile f(dir / "out.csv");
    AtomicDirectory d(dir / "set");
  }
  EXPECT_FALSE(fs::exists(dir / ("out.csv.tmp-" + dead + "-0")));
  EXPECT_FALSE(fs::exists(dir / ("set.tmp-" + dead + "-3")));
  EXPECT_FALSE(fs::exists(dir / ("set.tmp-" + dead + "-3.tmp-" + dead + "-4")));
  EXPECT_TRUE(fs::exists(dir / ("out.csv.tmp-" + alive + "-0")));
  EXPECT_TRUE(fs::exists(dir / ("other.csv.tmp-" + dead + "-0")));
  EXPECT_TRUE(fs::exists(dir / "out.csv.tmp-notes"));
}

TEST(AtomicDirectory, ForeignFolderNeedsForceAndOwnFolderDoesNot) {
  fs::path dir = scratch("foreign");
  fs::create_directories(dir / "mine");
  std::ofstream(dir / "mine" / "notes.txt") << "keep me";
  const std::string msg = error_of([&] { AtomicDirectory d(dir / "mine"); });
  EXPECT_NE(msg.find("--force"), std::string::npos) << msg;
  EXPECT_NE(msg.find("notes.txt"), std::string::npos) << msg;
  EXPECT_EQ(read_all(dir / "mine" / "notes.txt"), "keep me");
  // Made by startrail (marker): replaced without --force; the marker travels along.
  {
    AtomicDirectory d(dir / "ours");
    std::ofstream(d.file("a.txt")) << "1";
    d.commit();
  }
  EXPECT_TRUE(fs::exists(dir / "ours" / kOutputMarker));
  {
    AtomicDirectory d(dir / "ours");
    std::ofstream(d.file("b.txt")) << "2";
    d.commit();
  }
  EXPECT_FALSE(fs::exists(dir / "ours" / "a.txt"));
  EXPECT_TRUE(fs::exists(dir / "ours" / "b.txt"));
  // --force replaces the foreign folder.
  {
    AtomicDirectoryOptions o;
    o.force = true;
    AtomicDirectory d(dir / "mine", o);
    d.commit();
  }
  EXPECT_FALSE(fs::exists(dir / "mine" / "notes.txt"));
  // Not a folder, a device, the current folder: refused.
  std::ofstream(dir / "plain") << "x";
  EXPECT_THROW(AtomicDirectory(dir / "plain"), Error);
  EXPECT_EQ(read_all(dir / "plain"), "x");
  EXPECT_THROW(AtomicDirectory("-"), Error);
  EXPECT_THROW(AtomicDirectory(fs::current_path()), Error);
  EXPECT_TRUE(temporaries(dir).empty());
}

TEST(OutputPlan, RefusesInputsAndOverlappingOutputs) {
  fs::path dir = scratch("plan");
  fs::create_directories(dir / "frames");
  std::ofstream(dir / "frames" / "a.fits") << "frame";
  std::ofstream(dir / "points.csv") << "frame,time_s,x,y\n";
  fs::create_hard_link(dir / "points.csv", dir / "hard.csv");
  fs::create_symlink("points.csv", dir / "soft.csv");
  auto plan_with_inputs = [&] {
    OutputPlan p;
    p.add_input(dir / "frames");
    p.add_input(dir / "frames" / "a.fits");
    p.add_input(dir / "points.csv");
    return p;
  };
  struct Case {
    const char* what;
    std::function<void(OutputPlan&)> add;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"file = input", [&](OutputPlan& p) { p.add_file("--out", dir / "points.csv"); },
       "is an input"},
      {"hard link to input", [&](OutputPlan& p) { p.add_file("--out", dir / "hard.csv"); },
       "is an input"},
      {"symlink to input", [&](OutputPlan& p) { p.add_file("--out", dir / "soft.csv"); },
       "is an input"},
      {"file = input frame", [&](OutputPlan& p) { p.add_file("--out", dir / "frames" / "a.fits"); },
       "is an input"},
      {"folder = input folder", [&](OutputPlan& p) { p.add_folder("--overlay", dir / "frames"); },
       "is the input"},
      {"folder holds input", [&](OutputPlan& p) { p.add_folder("--overlay", dir, true); },
       "holds the input"},
      {"same output twice",
       [&](OutputPlan& p) {
         p.add_file("--out", dir / "t.csv");
         p.add_file("--trail", dir / "t.csv");
       },
       "also given as --out"},
      {"file inside output folder",
       [&](OutputPlan& p) {
         p.add_folder("--overlay", dir / "ov");
         p.add_file("--out", dir / "ov" / "p.csv");
       },
       "inside the folder of --overlay"},
      {"stdout for a PNG", [&](OutputPlan& p) { p.add_file("--trail", "-"); }, "only for CSV"},
      {"stdout twice",
       [&](OutputPlan& p) {
         p.add_file("--out", "-", true);
         p.add_file("--other", "-", true);
       },
       "already taken"},
  };
  for (const auto& c : cases) {
    OutputPlan p = plan_with_inputs();
    const std::string msg = error_of([&] { c.add(p); });
    EXPECT_NE(msg.find(c.message), std::string::npos) << c.what << ": " << msg;
  }
  // Inputs survive, no output or temporary appeared.
  EXPECT_EQ(read_all(dir / "frames" / "a.fits"), "frame");
  EXPECT_EQ(read_all(dir / "points.csv"), "frame,time_s,x,y\n");
  EXPECT_FALSE(fs::exists(dir / "t.csv"));
  EXPECT_FALSE(fs::exists(dir / "ov"));
  EXPECT_TRUE(temporaries(dir).empty());
}

TEST(OutputPlan, AllOutputsOrNone) {
  fs::path dir = scratch("plan_all");
  {
    // The work fails after both outputs were written to their staging paths.
    OutputPlan p;
    const fs::path a = p.add_file("--out", dir / "t.csv");
    const fs::path b = p.add_folder("--overlay", dir / "ov");
    std::ofstream(a) << "x\n";
    std::ofstream(b / "f.png") << "png";
  }
  EXPECT_TRUE(fs::is_empty(dir));
  // The second output is unwritable: refused before any work, the first leaves nothing.
  {
    OutputPlan p;
    p.add_file("--out", dir / "t.csv");
    EXPECT_THROW(p.add_file("--trail", dir / "missing" / "t.png"), Error);
  }
  EXPECT_TRUE(fs::is_empty(dir));
  {
    OutputPlan p;
    const fs::path a = p.add_file("--out", dir / "t.csv");
    const fs::path b = p.add_folder("--overlay", dir / "ov");
    std::ofstream(a) << "x\n";
    std::ofstream(b / "f.png") << "png";
    p.commit();
  }
  EXPECT_EQ(read_all(dir / "t.csv"), "x\n");
  EXPECT_TRUE(fs::exists(dir / "ov" / "f.png"));
  EXPECT_TRUE(temporaries(dir).empty());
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
  // A repeated row (a file appended twice) is refused, naming both lines.
  std::ofstream(dir / "dup.csv") << "frame,time_s,x,y\n0,0,1,2\n0,0,3,4\n0,0,1,2\n";
  try {
    read_star_points(dir / "dup.csv");
    ADD_FAILURE() << "duplicate accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dup.csv:4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("repeats line 2"), std::string::npos) << e.what();
  }
  // The same position in another frame is another point.
  std::ofstream(dir / "two.csv") << "frame,time_s,x,y\n0,0,1,2\n1,1,1,2\n";
  EXPECT_EQ(read_star_points(dir / "two.csv").size(), 2u);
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
