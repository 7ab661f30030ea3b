#include "startrail/track/trajectory.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <utility>

#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {

std::vector<Trajectory> read_trajectories(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::read(path);
  const std::size_t c_id = t.column("trajectory");
  const StarPointColumns columns(t);
  struct Row {
    StarPoint p;
    std::size_t line;
  };
  std::map<long long, std::vector<Row>> by_id;
  // One star point belongs to at most one trajectory: the same point (frame and position)
  // under two ids would be corrected and counted twice downstream.
  std::map<std::tuple<int, double, double>, std::pair<long long, std::size_t>> owner;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const std::size_t line = t.line_of(r);
    const long long id = t.integer(r, c_id);
    if (id < 1 || id > 2000000000)
      throw Error(fmt::format("{}:{}: column 'trajectory': expected an id >= 1, got {}", t.source(),
                              line, id));
    const StarPoint p = columns.read(t, r);
    const auto [it, fresh] = owner.emplace(std::make_tuple(p.frame, p.x, p.y), std::pair{id, line});
    if (!fresh && it->second.first != id)
      throw Error(fmt::format(
          "{}:{}: the point of frame {} at x = {}, y = {} is already in trajectory {} (line {}); "
          "a star point belongs to one trajectory",
          t.source(), line, p.frame, p.x, p.y, it->second.first, it->second.second));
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
  s << "trajectory," << kStarPointCsvColumns << "\n";
  std::string buf;
  for (const auto& traj : trajectories) {
    for (const auto& p : traj.points) {
      buf = fmt::format("{},", traj.id);
      append_star_point_fields(buf, p);
      buf += '\n';
      s << buf;
    }
  }
  out.commit();
}

}  // namespace startrail
