#include "startrail/cli/option_checks.h"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace startrail::cli {
namespace {

std::string with_unit(double v, const std::string& unit) {
  return unit.empty() ? fmt::format("{:g}", v) : fmt::format("{:g} {}", v, unit);
}

// Parses the whole of `s` as a number; false if it is not one.
bool parse_number(const std::string& s, double& v) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  v = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

CLI::Validator make(double lo, double hi, bool lo_open, bool whole, const std::string& unit) {
  const std::string range = lo_open ? fmt::format("> {:g} and ≤ {}", lo, with_unit(hi, unit))
                                    : fmt::format("between {:g} and {}", lo, with_unit(hi, unit));
  const std::string kind = whole ? "a whole number" : "a number";
  CLI::Validator v(
      [=](std::string& s) -> std::string {
        double x = 0;
        if (!parse_number(s, x)) return fmt::format("expected {} {}, got '{}'", kind, range, s);
        if (!std::isfinite(x)) return fmt::format("expected a finite number {}, got {}", range, s);
        if (whole && x != std::floor(x))
          return fmt::format("expected a whole number {}, got {}", range, s);
        if ((lo_open ? !(x > lo) : !(x >= lo)) || !(x <= hi))
          return fmt::format("must be {}, got {}", range, with_unit(x, unit));
        return {};
      },
      range);
  return v;
}

}  // namespace

CLI::Validator in_range(double lo, double hi, const std::string& unit) {
  return make(lo, hi, false, false, unit);
}
CLI::Validator above(double lo, double hi, const std::string& unit) {
  return make(lo, hi, true, false, unit);
}
CLI::Validator whole_in_range(long long lo, long long hi, const std::string& unit) {
  return make(static_cast<double>(lo), static_cast<double>(hi), false, true, unit);
}

}  // namespace startrail::cli
