#include "startrail/core/star_point.h"

#include <fmt/format.h>

#include <cmath>

#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {

std::vector<StarPoint> read_star_points(const std::filesystem::path& path) {
  CsvTable t = CsvTable::read(path);
  const std::size_t c_frame = t.column("frame"), c_time = t.column("time_s"), c_x = t.column("x"),
                    c_y = t.column("y");
  auto optional_col = [&](const char* name) -> long long {
    return t.has_column(name) ? static_cast<long long>(t.column(name)) : -1;
  };
  const long long c_flux = optional_col("flux"), c_peak = optional_col("peak"),
                  c_pix = optional_col("pixels"), c_sig = optional_col("sigma_xy"),
                  c_flags = optional_col("flags"), c_len = optional_col("streak_length"),
                  c_ang = optional_col("streak_angle_deg"), c_hip = optional_col("hip");
  std::vector<StarPoint> points;
  points.reserve(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    StarPoint p;
    long long frame = t.integer(r, c_frame);
    if (frame < 0 || frame > 100000000)
      throw Error(fmt::format("{}:{}: frame {} out of range", t.source(), t.line_of(r), frame));
    p.frame = static_cast<int>(frame);
    p.time_s = t.number(r, c_time);
    p.x = t.number(r, c_x);
    p.y = t.number(r, c_y);
    auto num = [&](long long c, double def) {
      return c < 0 ? def : t.number(r, static_cast<std::size_t>(c));
    };
    p.flux = num(c_flux, 0);
    p.peak = num(c_peak, 0);
    p.pixels = c_pix < 0 ? 0 : static_cast<int>(t.integer(r, static_cast<std::size_t>(c_pix)));
    p.sigma_xy = num(c_sig, 0);
    p.flags = c_flags < 0
                  ? 0u
                  : static_cast<std::uint32_t>(t.integer(r, static_cast<std::size_t>(c_flags)));
    p.streak_length = num(c_len, 0);
    p.streak_angle = num(c_ang, 0) * M_PI / 180.0;
    p.hip = c_hip < 0 ? 0 : t.integer(r, static_cast<std::size_t>(c_hip));
    points.push_back(p);
  }
  return points;
}

void write_star_points(const std::filesystem::path& path, const std::vector<StarPoint>& points) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << "frame,time_s,x,y,flux,peak,pixels,sigma_xy,flags,streak_length,streak_angle_deg,hip\n";
  for (const auto& p : points) {
    s << fmt::format("{},{},{:.6f},{:.6f},{:.3f},{:.3f},{},{:.6f},{},{:.4f},{:.4f},{}\n", p.frame,
                     format_number(p.time_s), p.x, p.y, p.flux, p.peak, p.pixels, p.sigma_xy,
                     p.flags, p.streak_length, p.streak_angle * 180.0 / M_PI, p.hip);
  }
  out.commit();
}

}  // namespace startrail
