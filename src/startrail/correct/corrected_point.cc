#include "startrail/correct/corrected_point.h"

#include <fmt/format.h>

#include <array>
#include <utility>

#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"

namespace startrail {
namespace {

constexpr std::array<std::pair<CorrectionStatus, std::string_view>, 4> kStatusNames{{
    {CorrectionStatus::kCorrected, "corrected"},
    {CorrectionStatus::kNoCandidate, "no_candidate"},
    {CorrectionStatus::kNotFitted, "not_fitted"},
    {CorrectionStatus::kModelMisfit, "model_misfit"},
}};

}  // namespace

std::string_view to_string(CorrectionStatus status) {
  for (const auto& [s, name] : kStatusNames)
    if (s == status) return name;
  return "unknown";
}

std::optional<CorrectionStatus> parse_correction_status(std::string_view name) {
  for (const auto& [s, n] : kStatusNames)
    if (n == name) return s;
  return std::nullopt;
}

std::vector<CorrectedPoint> read_corrected_points(const std::filesystem::path& path) {
  const CsvTable t = CsvTable::read(path);
  const std::size_t c_id = t.column("trajectory");
  const std::size_t c_x = t.column("x_corr");
  const std::size_t c_y = t.column("y_corr");
  const std::size_t c_status = t.column("status");
  const long long c_sigma =
      t.has_column("sigma_corr") ? static_cast<long long>(t.column("sigma_corr")) : -1;
  const StarPointColumns columns(t);
  std::vector<CorrectedPoint> out;
  out.reserve(t.rows());
  for (std::size_t r = 0; r < t.rows(); ++r) {
    CorrectedPoint c;
    const long long id = t.integer(r, c_id);
    if (id < 1 || id > 2000000000)
      throw Error(fmt::format("{}:{}: column 'trajectory': expected an id >= 1, got {}", t.source(),
                              t.line_of(r), id));
    c.trajectory = static_cast<int>(id);
    c.point = columns.read(t, r);
    c.x_corr = t.number(r, c_x);
    c.y_corr = t.number(r, c_y);
    if (c_sigma >= 0) {
      c.sigma_corr = t.number(r, static_cast<std::size_t>(c_sigma));
      if (c.sigma_corr < 0)
        throw Error(fmt::format("{}:{}: column 'sigma_corr': expected >= 0, got {}", t.source(),
                                t.line_of(r), c.sigma_corr));
    }
    const auto status = parse_correction_status(t.text(r, c_status));
    if (!status)
      throw Error(
          fmt::format("{}:{}: column 'status': expected corrected, no_candidate, not_fitted or "
                      "model_misfit, got '{}'",
                      t.source(), t.line_of(r), t.text(r, c_status)));
    c.status = *status;
    out.push_back(c);
  }
  return out;
}

void write_corrected_points(const std::filesystem::path& path,
                            const std::vector<CorrectedPoint>& points) {
  AtomicFile out(path);
  auto& s = out.stream();
  s << "trajectory," << kStarPointCsvColumns << ",x_corr,y_corr,sigma_corr,status\n";
  std::string buf;
  for (const auto& c : points) {
    buf = fmt::format("{},", c.trajectory);
    append_star_point_fields(buf, c.point);
    buf += fmt::format(",{:.6f},{:.6f},{:.6f},{}\n", c.x_corr, c.y_corr, c.sigma_corr,
                       to_string(c.status));
    s << buf;
  }
  out.commit();
}

}  // namespace startrail
