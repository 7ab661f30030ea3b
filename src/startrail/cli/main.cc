#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <new>

#include "startrail/cli/commands.h"
#include "startrail/cli/exit_status.h"
#include "startrail/core/atomic_output.h"
#include "startrail/core/error.h"

int main(int argc, char** argv) {
  // First: block termination signals before any thread starts (temporaries are removed on them).
  startrail::install_interrupt_cleanup();
  CLI::App app{"startrail: star sensor toolkit (the commands are listed below)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "startrail 0.1.0");
  startrail::cli::add_demo_command(app);
  startrail::cli::add_catalog_command(app);
  startrail::cli::add_simulate_command(app);
  startrail::cli::add_extract_command(app);
  startrail::cli::add_track_command(app);
  startrail::cli::add_evaluate_command(app);
  startrail::cli::add_report_command(app);
  startrail::cli::add_fit_command(app);
  startrail::cli::add_correct_command(app);
  startrail::cli::add_experiment_command(app);
  startrail::cli::add_database_command(app);
  startrail::cli::add_attitude_command(app);
  startrail::cli::add_solve_command(app);
  startrail::cli::add_evaluate_attitude_command(app);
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
