#include "startrail/image/frame_times.h"

#include <fmt/format.h>

#include <cmath>

#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {
namespace fs = std::filesystem;

std::map<std::string, double> read_frame_times(const fs::path& csv_path) {
  const CsvTable table = CsvTable::read(csv_path);
  const std::size_t file_col = table.column("file");
  const std::size_t time_col = table.column("time_s");
  std::map<std::string, double> times;
  for (std::size_t r = 0; r < table.rows(); ++r) {
    const std::string& file = table.text(r, file_col);
    if (file.empty()) {
      throw Error(fmt::format("{}:{}: column 'file': empty file name", csv_path.string(),
                              table.line_of(r)));
    }
    const double t = table.number(r, time_col);
    if (!times.emplace(file, t).second) {
      throw Error(fmt::format("{}:{}: column 'file': '{}' is listed twice", csv_path.string(),
                              table.line_of(r), file));
    }
  }
  return times;
}

double frame_time_from_rate(std::size_t index, double rate_hz, double t0_s) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0) {
    throw Error(
        fmt::format("frame rate must be a finite number > 0 (frames per second), got {}", rate_hz));
  }
  return t0_s + static_cast<double>(index) / rate_hz;
}

std::optional<double> lookup_frame_time(const std::map<std::string, double>& times,
                                        const fs::path& frame) {
  if (auto it = times.find(frame.string()); it != times.end()) return it->second;
  if (auto it = times.find(frame.lexically_normal().string()); it != times.end()) {
    return it->second;
  }
  if (auto it = times.find(frame.filename().string()); it != times.end()) return it->second;
  return std::nullopt;
}

double resolve_frame_time(const FrameTimeSources& sources, const fs::path& frame, std::size_t index,
                          const FrameInfo& info) {
  if (sources.csv_times) {
    if (auto t = lookup_frame_time(*sources.csv_times, frame)) return *t;
    throw Error(
        fmt::format("frame '{}' is not listed in the frame-times CSV (looked up as "
                    "'{}' and '{}')",
                    frame.string(), frame.string(), frame.filename().string()));
  }
  if (sources.rate_hz) return frame_time_from_rate(index, *sources.rate_hz, sources.t0_s);
  if (info.time_s) return *info.time_s;
  throw Error(
      fmt::format("frame '{}' has no time: its header has no TIME_S card; give a "
                  "frame-times CSV (file,time_s) or a frame rate",
                  frame.string()));
}

}  // namespace startrail
