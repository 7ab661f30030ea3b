// Placeholder until the 'extract' subcommand lands; it fails loudly rather than pretending.
#include "startrail/cli/commands.h"
#include "startrail/core/error.h"

namespace startrail::cli {

void add_extract_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("extract", "(not yet implemented)");
  cmd->callback([] { throw Error("'extract' is not implemented yet"); });
}

}  // namespace startrail::cli
