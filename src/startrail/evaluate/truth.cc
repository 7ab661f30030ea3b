#include "startrail/evaluate/truth.h"

#include <fmt/format.h>

#include <map>
#include <tuple>

#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {

std::vector<TruthStar> read_truth_stars(const std::filesystem::path& path) {
  CsvTable t = CsvTable::read(path);
  const std::size_t c_frame = t.column("frame"), c_hip = t.column("hip"), c_v = t.column("vmag"),
                    c_xm = t.column("x_mid"), c_ym = t.column("y_mid"), c_xa = t.column("x_avg"),
                    c_ya = t.column("y_avg"), c_ph = t.column("photons");
  std::vector<TruthStar> out;
  out.reserve(t.rows());
  std::map<std::tuple<int, long long, double, double>, std::size_t> seen;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    TruthStar s;
    s.frame = static_cast<int>(t.integer(r, c_frame));
    s.hip = t.integer(r, c_hip);
    s.vmag = t.number(r, c_v);
    s.x_mid = t.number(r, c_xm);
    s.y_mid = t.number(r, c_ym);
    s.x_avg = t.number(r, c_xa);
    s.y_avg = t.number(r, c_ya);
    s.photons = t.number(r, c_ph);
    // A repeated row (same frame, star and position) would count the star twice.
    {
      const auto [it, fresh] =
          seen.emplace(std::make_tuple(s.frame, s.hip, s.x_avg, s.y_avg), t.line_of(r));
      if (!fresh)
        throw Error(
            fmt::format("{}:{}: frame {}, hip {} at the same position repeats line {}; remove "
                        "the duplicate rows",
                        t.source(), t.line_of(r), s.frame, s.hip, it->second));
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace startrail
