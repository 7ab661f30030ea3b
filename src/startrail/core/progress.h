#pragma once
// A progress bar with an estimate of the time left, for long commands (simulate, extract of
// many frames, experiments): drawn on a terminal only, so logs and pipes stay clean.
//   ProgressBar bar("extract", files.size(), {.enabled = !quiet});
//   … bar.advance();   // from any thread
// The line is redrawn at most every `min_interval_s` and cleared when finished.
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <mutex>
#include <string>

namespace startrail {

struct ProgressOptions {
  bool enabled = true;          // false: never draw (e.g. --quiet)
  bool require_tty = true;      // draw only if the sink is a terminal (default: yes)
  double min_interval_s = 0.1;  // redraw at most this often
  int bar_width = 28;           // characters of the bar itself
};

// Default options, drawing only if `enabled` (e.g. !quiet).
inline ProgressOptions progress_options(bool enabled) {
  ProgressOptions o;
  o.enabled = enabled;
  return o;
}

class ProgressBar {
 public:
  ProgressBar(std::string label, std::size_t total, ProgressOptions options = {},
              std::FILE* sink = stderr);
  ~ProgressBar();  // finish()
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // Thread-safe.
  void advance(std::size_t n = 1);
  void set(std::size_t done);
  // Clears the line (once); later calls do nothing.
  void finish();
  bool drawing() const { return drawing_; }

  // One line of the bar: "label [#####······]  12/40  30%  0:07 left" (no time left before
  // the first item is done). Pure, for tests.
  static std::string format_line(const std::string& label, std::size_t done, std::size_t total,
                                 double elapsed_s, int bar_width);
  // "m:ss", or "h:mm:ss" from an hour on.
  static std::string format_duration(double seconds);

 private:
  void draw_locked(bool force);

  std::string label_;
  std::size_t total_;
  ProgressOptions options_;
  std::FILE* sink_;
  bool drawing_ = false;
  bool finished_ = false;
  std::size_t done_ = 0;
  std::size_t last_len_ = 0;
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::mutex mutex_;
};

}  // namespace startrail
