// Placeholder until the 'simulate' subcommand lands; it fails loudly rather than pretending.
#include "startrail/cli/commands.h"
#include "startrail/core/error.h"

namespace startrail::cli {

void add_simulate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("simulate", "(not yet implemented)");
  cmd->callback([] { throw Error("'simulate' is not implemented yet"); });
}

}  // namespace startrail::cli
