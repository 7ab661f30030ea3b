// Placeholder until the 'track' subcommand lands; it fails loudly rather than pretending.
#include "startrail/cli/commands.h"
#include "startrail/core/error.h"

namespace startrail::cli {

void add_track_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("track", "(not yet implemented)");
  cmd->callback([] { throw Error("'track' is not implemented yet"); });
}

}  // namespace startrail::cli
