#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <new>
#include <string_view>

#include "startrail/cli/commands.h"
#include "startrail/cli/exit_status.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"
#include "startrail/core/huge_pages.h"

int main(int argc, char** argv) {
  // First: block termination signals before any thread starts (temporaries are removed on them).
  startrail::install_interrupt_cleanup();
  startrail::use_huge_pages_for_heap();  // core/huge_pages.h: page faults cost ms here
  CLI::App app{"startrail: star sensor toolkit (the commands are listed below)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "startrail 0.1.0");
  // Only the named command's options are built: building all of them costs ≈ 2 ms of every
  // process. None for --version; all for --help, no command or an unknown word (messages list
  // them); a command added without a name here is always built.
  struct Command {
    const char* name;
    void (*add)(CLI::App&);
  };
  const Command commands[] = {
      {"demo", startrail::cli::add_demo_command},
      {"catalog", startrail::cli::add_catalog_command},
      {"simulate", startrail::cli::add_simulate_command},
      {"extract", startrail::cli::add_extract_command},
      {"track", startrail::cli::add_track_command},
      {"evaluate", startrail::cli::add_evaluate_command},
      {"report", startrail::cli::add_report_command},
      {"fit", startrail::cli::add_fit_command},
      {"correct", startrail::cli::add_correct_command},
      {"experiment", startrail::cli::add_experiment_command},
      {"database", startrail::cli::add_database_command},
      {"attitude", startrail::cli::add_attitude_command},
      {"solve", startrail::cli::add_solve_command},
      {"evaluate", startrail::cli::add_evaluate_attitude_command},  // after add_evaluate_command
  };
  const std::string_view named = startrail::cli::command_word(argc, argv);
  bool known = false;
  for (const Command& c : commands) known = known || c.name == named;
  for (const Command& c : commands)
    if (named != "--version" && (!known || c.name == named)) c.add(app);
  // Exit status scheme: cli/exit_status.h.
  startrail::cli::add_exit_status_footer(app);
  if (auto status = startrail::cli::check_command_names(app, argc, argv)) return *status;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::fprintf(stderr, "startrail: usage error: %s\nRun with --help for the options.\n",
                 e.what());
    return startrail::cli::kExitUsage;
  } catch (const startrail::Error& e) {
    std::fprintf(stderr, "startrail: error: %s\n", e.what());
    return startrail::cli::kExitBadInput;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "startrail: internal error: out of memory\n");
    return startrail::cli::kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "startrail: internal error: %s\n", e.what());
    return startrail::cli::kExitInternal;
  }
  return startrail::cli::kExitDone;
}
