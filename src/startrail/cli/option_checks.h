#pragma once
// Range checks for numeric options, as CLI11 validators: a value that is not a number, not
// finite (nan, inf) or outside the option's documented physical range is a usage error
// (exit 2) whose message names the option as typed and the unit, with readable numbers
// ("--sigma: must be > 0 and ≤ 1000, got -1"). Every numeric option of every command uses
// one of these, so nothing odd is accepted without a word.
#include <CLI/CLI.hpp>
#include <string>

namespace startrail::cli {

// A finite number in [lo, hi]; unit (e.g. "px", "s") is shown in messages and --help.
CLI::Validator in_range(double lo, double hi, const std::string& unit = "");
// A finite number in (lo, hi] (lo excluded, e.g. "> 0").
CLI::Validator above(double lo, double hi, const std::string& unit = "");
// A whole number in [lo, hi].
CLI::Validator whole_in_range(long long lo, long long hi, const std::string& unit = "");

}  // namespace startrail::cli
