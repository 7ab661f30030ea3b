// Placeholder until the 'demo' subcommand lands; it fails loudly rather than pretending.
#include "startrail/cli/commands.h"
#include "startrail/core/error.h"

namespace startrail::cli {

void add_demo_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("demo", "(not yet implemented)");
  cmd->callback([] { throw Error("'demo' is not implemented yet"); });
}

}  // namespace startrail::cli
