#include "startrail/cli/exit_status.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

namespace startrail::cli {
namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::vector<std::string> names_of(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; }))
    names.push_back(s->get_name());
  return names;
}

// "unknown command 'x' (did you mean 'y'?); commands: a, b" for the subcommands of `app`.
int refuse(const CLI::App& app, const std::string& path, const std::string& word) {
  const std::vector<std::string> names = names_of(app);
  std::string best;
  std::size_t best_d = 3;  // suggest only close names
  for (const auto& n : names) {
    const std::size_t d = n.rfind(word, 0) == 0 && !word.empty() ? 1 : edit_distance(word, n);
    if (d < best_d) {
      best_d = d;
      best = n;
    }
  }
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  std::fprintf(stderr, "startrail: usage error: %s\n",
               fmt::format("unknown command '{}'{}{}; the commands are: {} (see '{} --help')", word,
                           path == "startrail" ? "" : " for '" + path + "'",
                           best.empty() ? "" : " (did you mean '" + best + "'?)", list, path)
                   .c_str());
  return kExitUsage;
}

}  // namespace

const char* exit_status_footer() {
  return "Exit status: 0 done; 1 bad input (the message names the file, line, field or "
         "option); 2 usage error (unknown command or option, missing or malformed value, a "
         "value outside the option's range); 3 internal error; 128+N killed by signal N "
         "(no temporary file is left behind).";
}

void add_exit_status_footer(CLI::App& app) {
  app.footer(exit_status_footer());
  for (CLI::App* s : app.get_subcommands([](CLI::App*) { return true; }))
    add_exit_status_footer(*s);
}

std::string_view command_word(int argc, const char* const* argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--help" || a == "-h") return {};
    if (a == "--version") return a;
    if (a.empty() || a[0] != '-') return a;
  }
  return {};
}

std::optional<int> check_command_names(const CLI::App& app, int argc, const char* const* argv) {
  // The top level takes only flags (--help, --version): its first word is the command.
  int i = 1;
  while (i < argc && argv[i][0] == '-') {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h" || a == "--version") return std::nullopt;
    ++i;
  }
  if (i >= argc) {
    std::string list;
    for (const auto& n : names_of(app)) list += (list.empty() ? "" : ", ") + n;
    std::fprintf(stderr,
                 "startrail: usage error: a command is required: %s (see 'startrail --help')\n",
                 list.c_str());
    return kExitUsage;
  }
  const std::string word = argv[i];
  const CLI::App* cmd = nullptr;
  for (const CLI::App* s : app.get_subcommands([](const CLI::App*) { return true; }))
    if (s->check_name(word)) cmd = s;
  if (!cmd) return refuse(app, "startrail", word);
  // A command with its own subcommands and no positional arguments: the word right after it,
  // if not an option, must name one of them.
  if (names_of(*cmd).empty()) return std::nullopt;
  const bool needs_sub = cmd->get_require_subcommand_min() > 0;
  if (needs_sub &&
      (i + 1 >= argc || (argv[i + 1][0] == '-' && std::string(argv[i + 1]) != "--help" &&
                         std::string(argv[i + 1]) != "-h"))) {
    std::string list;
    for (const auto& n : names_of(*cmd)) list += (list.empty() ? "" : ", ") + n;
    std::fprintf(stderr,
                 "startrail: usage error: 'startrail %s' needs a command: %s (see 'startrail %s "
                 "--help')\n",
                 cmd->get_name().c_str(), list.c_str(), cmd->get_name().c_str());
    return kExitUsage;
  }
  if (i + 1 >= argc || argv[i + 1][0] == '-') return std::nullopt;
  for (const CLI::Option* o : cmd->get_options())
    if (o->get_positional()) return std::nullopt;
  const std::string sub = argv[i + 1];
  for (const CLI::App* s : cmd->get_subcommands([](const CLI::App*) { return true; }))
    if (s->check_name(sub)) return std::nullopt;
  return refuse(*cmd, "startrail " + cmd->get_name(), sub);
}

}  // namespace startrail::cli
