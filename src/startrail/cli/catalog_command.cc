// Placeholder until the 'catalog' subcommand lands; it fails loudly rather than pretending.
#include "startrail/cli/commands.h"
#include "startrail/core/error.h"

namespace startrail::cli {

void add_catalog_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("catalog", "(not yet implemented)");
  cmd->callback([] { throw Error("'catalog' is not implemented yet"); });
}

}  // namespace startrail::cli
