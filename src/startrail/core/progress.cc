#include "startrail/core/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace startrail {

ProgressBar::ProgressBar(std::string label, std::size_t total, ProgressOptions options,
                         std::FILE* sink)
    : label_(std::move(label)), total_(total), options_(options), sink_(sink) {
  drawing_ = options_.enabled && sink_ != nullptr && total_ > 0 &&
             (!options_.require_tty || ::isatty(::fileno(sink_)) == 1);
  start_ = last_draw_ = std::chrono::steady_clock::now();
  if (drawing_) {
    std::lock_guard<std::mutex> lock(mutex_);
    draw_locked(true);
  }
}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::advance(std::size_t n) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = std::min(total_, done_ + n);
  if (drawing_ && !finished_) draw_locked(done_ == total_);
}

void ProgressBar::set(std::size_t done) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = std::min(total_, done);
  if (drawing_ && !finished_) draw_locked(done_ == total_);
}

void ProgressBar::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (!drawing_) return;
  std::string clear(last_len_ + 2, ' ');
  clear.front() = '\r';
  clear.back() = '\r';
  std::fputs(clear.c_str(), sink_);
  std::fflush(sink_);
}

void ProgressBar::draw_locked(bool force) {
  const auto now = std::chrono::steady_clock::now();
  if (!force && std::chrono::duration<double>(now - last_draw_).count() < options_.min_interval_s)
    return;
  last_draw_ = now;
  const std::string line =
      format_line(label_, done_, total_, std::chrono::duration<double>(now - start_).count(),
                  options_.bar_width);
  std::string out(1, '\r');
  out.append(line);
  if (line.size() < last_len_) out.append(last_len_ - line.size(), ' ');
  last_len_ = line.size();
  std::fputs(out.c_str(), sink_);
  std::fflush(sink_);
}

std::string ProgressBar::format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) seconds = 0;
  const auto s = static_cast<long long>(std::llround(seconds));
  if (s >= 3600) return fmt::format("{}:{:02d}:{:02d}", s / 3600, (s / 60) % 60, s % 60);
  return fmt::format("{}:{:02d}", s / 60, s % 60);
}

std::string ProgressBar::format_line(const std::string& label, std::size_t done, std::size_t total,
                                     double elapsed_s, int bar_width) {
  const double f = total ? static_cast<double>(done) / static_cast<double>(total) : 1.0;
  const int filled = static_cast<int>(std::floor(f * bar_width));
  std::string bar(static_cast<std::size_t>(std::max(0, filled)), '#');
  bar += std::string(static_cast<std::size_t>(std::max(0, bar_width - filled)), '.');
  std::string line = fmt::format("{} [{}] {}/{} {:3.0f}%", label, bar, done, total, 100.0 * f);
  if (done > 0 && done < total) {
    const double left = elapsed_s / static_cast<double>(done) * static_cast<double>(total - done);
    line += "  " + format_duration(left) + " left";
  } else if (done == total) {
    line += "  " + format_duration(elapsed_s);
  }
  return line;
}

}  // namespace startrail
