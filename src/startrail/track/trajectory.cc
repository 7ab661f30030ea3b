#include "startrail/track/trajectory.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {

std::vector<Trajectory> read_trajectories(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::read(path);
  const std::size_t c_id = t.column("trajectory"), c_frame = t.column("frame"),
                    c_time = t.column("time_s"), c_x = t.column("x"), c_y = t.column("y");
  auto optional_col = [&](const char* name) -> long long {
    return t.has_column(name) ? static_cast<long long>(t.column(name)) : -1;
  };
  const long long c_flux = optional_col("flux"), c_peak = optional_col("peak"),
                  c_pix = optional_col("pixels"), c_sig = optional_col("sigma_xy"),
                  c_flags = optional_col("flags"), c_len = optional_col("streak_length"),
                  c_ang = optional_col("streak_angle_deg"), c_hip = optional_col("hip");
  struct Row {
    StarPoint p;
    std::size_t line;
  };
  std::map<long long, std::vector<Row>> by_id;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const std::size_t line = t.line_of(r);
    const long long id = t.integer(r, c_id);
    if (id < 1 || id > 2000000000)
      throw Error(fmt::format("{}:{}: column 'trajectory': expected an id >= 1, got {}", t.source(),
                              line, id));
    const long long frame = t.integer(r, c_frame);
    if (frame < 0 || frame > 100000000)
      throw Error(
          fmt::format("{}:{}: column 'frame': {} out of range [0, 1e8]", t.source(), line, frame));
    StarPoint p;
    p.frame = static_cast<int>(frame);
    p.time_s = t.number(r, c_time);
    p.x = t.number(r, c_x);
    p.y = t.number(r, c_y);
    auto num = [&](long long c, double def) {
      return c < 0 ? def : t.number(r, static_cast<std::size_t>(c));
    };
    auto integer = [&](long long c) {
      return c < 0 ? 0LL : t.integer(r, static_cast<std::size_t>(c));
    };
    p.flux = num(c_flux, 0);
    p.peak = num(c_peak, 0);
    p.pixels = static_cast<int>(integer(c_pix));
    p.sigma_xy = num(c_sig, 0);
    p.flags = static_cast<std::uint32_t>(integer(c_flags));
    p.streak_length = num(c_len, 0);
    p.streak_angle = num(c_ang, 0) * M_PI / 180.0;
    p.hip = integer(c_hip);
    by_id[id].push_back({p, line});
  }
  std::vector<Trajectory> out;
  out.reserve(by_id.size());
  for (auto& [id, rows] : by_id) {
    std::stable_sort(rows.begin(), rows.end(),
                     [](const Row& a, const Row& b) { return a.p.frame < b.p.frame; });
    Trajectory traj;
    traj.id = static_cast<int>(id);
    traj.points.reserve(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      if (i > 0) {
        const Row& a = rows[i - 1];
        const Row& b = rows[i];
        if (a.p.frame == b.p.frame)
          throw Error(
              fmt::format("{}:{}: trajectory {} has a second point in frame {} (first "
                          "at line {})",
                          t.source(), b.line, id, b.p.frame, a.line));
        if (!(b.p.time_s > a.p.time_s))
          throw Error(fmt::format(
              "{}:{}: trajectory {}: time_s {} of frame {} does not "
              "increase over frame {} (time_s {}, line {})",
              t.source(), b.line, id, b.p.time_s, b.p.frame, a.p.frame, a.p.time_s, a.line));
      }
      traj.points.push_back(rows[i].p);
    }
    out.push_back(std::move(traj));
  }
  return out;
}

void write_trajectories(const std::filesystem::path& path,
                        const std::vector<Trajectory>& trajectories) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << "trajectory,frame,time_s,x,y,flux,peak,pixels,sigma_xy,flags,streak_length,"
       "streak_angle_deg,hip\n";
  std::string buf;
  for (const auto& traj : trajectories) {
    for (const auto& p : traj.points) {
      buf.clear();
      fmt::format_to(std::back_inserter(buf),
                     "{},{},{},{:.6f},{:.6f},{:.3f},{:.3f},{},{:.6f},{},{:.4f},{:.4f},{}\n",
                     traj.id, p.frame, format_number(p.time_s), p.x, p.y, p.flux, p.peak, p.pixels,
                     p.sigma_xy, p.flags, p.streak_length, p.streak_angle * 180.0 / M_PI, p.hip);
      s << buf;
    }
  }
  out.commit();
}

}  // namespace startrail
