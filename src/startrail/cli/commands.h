#pragma once
// Each subcommand lives in its own file and registers itself on the application.
// A command's callback throws startrail::Error for bad input; main() turns that into a
// message on stderr and exit status 1.
#include <CLI/CLI.hpp>

namespace startrail::cli {

void add_catalog_command(CLI::App& app);
void add_simulate_command(CLI::App& app);
void add_extract_command(CLI::App& app);
void add_track_command(CLI::App& app);
void add_demo_command(CLI::App& app);
void add_evaluate_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_fit_command(CLI::App& app);
void add_correct_command(CLI::App& app);
void add_experiment_command(CLI::App& app);
void add_database_command(CLI::App& app);
void add_attitude_command(CLI::App& app);
void add_solve_command(CLI::App& app);
// Adds `evaluate attitude`; call after add_evaluate_command.
void add_evaluate_attitude_command(CLI::App& app);

}  // namespace startrail::cli
