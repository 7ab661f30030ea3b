#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "startrail/cli/commands.h"
#include "startrail/core/error.h"

int main(int argc, char** argv) {
  CLI::App app{
      "startrail: star sensor toolkit — simulate, extract, track, correct dynamic imaging "
      "errors, identify, attitude, evaluate"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "startrail 0.1.0");
  startrail::cli::add_demo_command(app);
  startrail::cli::add_catalog_command(app);
  startrail::cli::add_simulate_command(app);
  startrail::cli::add_extract_command(app);
  startrail::cli::add_track_command(app);
  startrail::cli::add_evaluate_command(app);
  startrail::cli::add_correct_kinematic_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const startrail::Error& e) {
    std::fprintf(stderr, "startrail: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "startrail: internal error: %s\n", e.what());
    return 3;
  }
  return 0;
}
