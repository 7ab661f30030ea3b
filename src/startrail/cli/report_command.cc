// `startrail report DIR`: one self-contained HTML file (inline SVG plots, no scripts, no
// network) of whatever results DIR holds; each section says which inputs it lacks.
#include <fmt/format.h>

#include <cstdio>
#include <memory>

#include "startrail/cli/commands.h"
#include "startrail/report/report_builder.h"

namespace startrail::cli {
namespace {

struct ReportArgs {
  std::string dir;
  std::string out;
  bool quiet = false;
};

void run_report(const ReportArgs& a) {
  const std::filesystem::path out =
      a.out.empty() ? std::filesystem::path(a.dir) / "report.html" : std::filesystem::path(a.out);
  const report::ReportResult r = report::write_report(a.dir, out);
  if (a.quiet) return;
  std::string text = fmt::format("wrote {} ({} KiB): {} sections with plots\n", out.string(),
                                 (r.html.size() + 1023) / 1024, r.shown.size());
  for (const auto& s : r.shown) text += "  shown:   " + s + "\n";
  for (const auto& s : r.missing) text += "  not yet: " + s + "\n";
  std::fputs(text.c_str(), stdout);
}

}  // namespace

void add_report_command(CLI::App& app) {
  auto a = std::make_shared<ReportArgs>();
  auto* cmd = app.add_subcommand(
      "report",
      "Write report.html for a results folder (e.g. the demo's): star map, trajectories, "
      "errors before/after correction, model surfaces, residuals, rate, attitude, experiments "
      "— each section when its files are there");
  cmd->add_option("dir", a->dir, "results folder")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", a->out, "output file (default: DIR/report.html)");
  cmd->add_flag("--quiet", a->quiet, "print nothing");
  cmd->callback([a] { run_report(*a); });
}

}  // namespace startrail::cli
