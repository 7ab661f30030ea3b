#include "startrail/core/progress.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <thread>
#include <vector>

namespace startrail {
namespace {

std::string read_all(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  char buf[256];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
  return s;
}

TEST(Progress, LineShowsBarCountPercentAndTimeLeft) {
  // 10 of 40 done in 5 s: 15 s left at the same pace.
  EXPECT_EQ(ProgressBar::format_line("extract", 10, 40, 5.0, 8),
            "extract [##......] 10/40  25%  0:15 left");
  EXPECT_EQ(ProgressBar::format_line("simulate", 0, 3, 1.0, 4), "simulate [....] 0/3   0%");
  EXPECT_EQ(ProgressBar::format_line("x", 3, 3, 61.0, 2), "x [##] 3/3 100%  1:01");
  EXPECT_EQ(ProgressBar::format_duration(3725), "1:02:05");
  EXPECT_EQ(ProgressBar::format_duration(-1), "0:00");
}

TEST(Progress, QuietWhenTheSinkIsNotATerminal) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    ProgressBar bar("work", 5, {}, f);
    EXPECT_FALSE(bar.drawing());
    for (int i = 0; i < 5; ++i) bar.advance();
  }
  EXPECT_EQ(read_all(f), "");
  std::fclose(f);
}

TEST(Progress, QuietWhenDisabled) {
  std::FILE* f = std::tmpfile();
  ProgressOptions o;
  o.enabled = false;
  o.require_tty = false;
  {
    ProgressBar bar("work", 5, o, f);
    bar.advance(5);
  }
  EXPECT_EQ(read_all(f), "");
  std::fclose(f);
}

TEST(Progress, DrawsAndClearsTheLineWhenAllowed) {
  std::FILE* f = std::tmpfile();
  ProgressOptions o;
  o.require_tty = false;
  o.min_interval_s = 0;
  o.bar_width = 4;
  {
    ProgressBar bar("work", 2, o, f);
    EXPECT_TRUE(bar.drawing());
    bar.advance();
    bar.advance();
  }
  const std::string s = read_all(f);
  EXPECT_NE(s.find("\rwork [##..] 1/2  50%"), std::string::npos) << s;
  EXPECT_NE(s.find("\rwork [####] 2/2 100%"), std::string::npos) << s;
  EXPECT_EQ(s.back(), '\r') << "the line is cleared at the end";
  std::fclose(f);
}

TEST(Progress, CountsFromManyThreads) {
  std::FILE* f = std::tmpfile();
  ProgressOptions o;
  o.require_tty = false;
  o.min_interval_s = 1e9;  // only the first and the final line
  o.bar_width = 2;
  {
    ProgressBar bar("t", 400, o, f);
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&] {
        for (int i = 0; i < 100; ++i) bar.advance();
      });
    }
    for (auto& t : threads) t.join();
  }
  EXPECT_NE(read_all(f).find("400/400 100%"), std::string::npos);
  std::fclose(f);
}

}  // namespace
}  // namespace startrail
