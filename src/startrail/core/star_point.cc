#include "startrail/core/star_point.h"

#include <fmt/format.h>

#include <cmath>
#include <iterator>
#include <map>
#include <tuple>

#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {

StarPointColumns::StarPointColumns(const CsvTable& t)
    : frame_(t.column("frame")), time_(t.column("time_s")), x_(t.column("x")), y_(t.column("y")) {
  auto optional_col = [&](const char* name) -> long long {
    return t.has_column(name) ? static_cast<long long>(t.column(name)) : -1;
  };
  flux_ = optional_col("flux");
  peak_ = optional_col("peak");
  pixels_ = optional_col("pixels");
  sigma_ = optional_col("sigma_xy");
  flags_ = optional_col("flags");
  length_ = optional_col("streak_length");
  angle_ = optional_col("streak_angle_deg");
  hip_ = optional_col("hip");
}

StarPoint StarPointColumns::read(const CsvTable& t, std::size_t r) const {
  StarPoint p;
  long long frame = t.integer(r, frame_);
  if (frame < 0 || frame > 100000000)
    throw Error(fmt::format("{}:{}: column 'frame': {} out of range [0, 1e8]", t.source(),
                            t.line_of(r), frame));
  p.frame = static_cast<int>(frame);
  p.time_s = t.number(r, time_);
  p.x = t.number(r, x_);
  p.y = t.number(r, y_);
  auto num = [&](long long c) { return c < 0 ? 0.0 : t.number(r, static_cast<std::size_t>(c)); };
  auto integer = [&](long long c) {
    return c < 0 ? 0LL : t.integer(r, static_cast<std::size_t>(c));
  };
  p.flux = num(flux_);
  p.peak = num(peak_);
  p.pixels = static_cast<int>(integer(pixels_));
  p.sigma_xy = num(sigma_);
  p.flags = static_cast<std::uint32_t>(integer(flags_));
  p.streak_length = num(length_);
  p.streak_angle = num(angle_) * M_PI / 180.0;
  p.hip = integer(hip_);
  return p;
}

void append_star_point_fields(std::string& out, const StarPoint& p) {
  fmt::format_to(std::back_inserter(out),
                 "{},{},{:.6f},{:.6f},{:.3f},{:.3f},{},{:.6f},{},{:.4f},{:.4f},{}", p.frame,
                 format_number(p.time_s), p.x, p.y, p.flux, p.peak, p.pixels, p.sigma_xy, p.flags,
                 p.streak_length, p.streak_angle * 180.0 / M_PI, p.hip);
}

std::vector<StarPoint> read_star_points(const std::filesystem::path& path) {
  CsvTable t = CsvTable::read(path);
  StarPointColumns columns(t);
  std::vector<StarPoint> points;
  points.reserve(t.rows());
  // A repeated row (same frame and position: e.g. a file appended twice) would become a second
  // star everywhere downstream: refused, naming both lines.
  std::map<std::tuple<int, double, double>, std::size_t> seen;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    points.push_back(columns.read(t, r));
    const StarPoint& p = points.back();
    const auto [it, fresh] = seen.emplace(std::make_tuple(p.frame, p.x, p.y), t.line_of(r));
    if (!fresh)
      throw Error(
          fmt::format("{}:{}: the star point of frame {} at x = {}, y = {} repeats line "
                      "{}; remove the duplicate rows",
                      t.source(), t.line_of(r), p.frame, p.x, p.y, it->second));
  }
  return points;
}

void write_star_points(const std::filesystem::path& path, const std::vector<StarPoint>& points) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << kStarPointCsvColumns << "\n";
  std::string line;
  for (const auto& p : points) {
    line.clear();
    append_star_point_fields(line, p);
    line += '\n';
    s << line;
  }
  out.commit();
}

}  // namespace startrail
