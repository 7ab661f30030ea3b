#pragma once
// startrail's exit status, one scheme for every command (documented in README and in every
// --help footer):
//   0  done (also "no solution", which is a result)
//   1  bad input: a file, its content or an option value refused by the check that needs the
//      data (the message names the file, line, field or option)
//   2  usage error: unknown command or option, missing or malformed value, a value outside
//      the option's documented range
//   3  internal error (a bug: please report it)
//   128 + N  killed by signal N (e.g. 130 for Ctrl-C); no temporary file is left behind
#include <CLI/CLI.hpp>
#include <optional>
#include <string_view>

namespace startrail::cli {

inline constexpr int kExitDone = 0;
inline constexpr int kExitBadInput = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitInternal = 3;

// The footer every --help ends with.
const char* exit_status_footer();

// Puts exit_status_footer() on the application and every (nested) subcommand.
void add_exit_status_footer(CLI::App& app);

// Before parsing: a command name that does not exist (at the top level, or right after a
// command that has its own subcommands) gets a message with the closest name and the list of
// commands, and exit status kExitUsage. Returns the status to exit with, or nothing.
std::optional<int> check_command_names(const CLI::App& app, int argc, const char* const* argv);

// The top-level word naming the command (the first argument; the top level takes only
// flags), "--version" when that comes first, or "" when there is none or --help comes first.
std::string_view command_word(int argc, const char* const* argv);

}  // namespace startrail::cli
