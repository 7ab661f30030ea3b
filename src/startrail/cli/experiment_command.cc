// `startrail experiment paper|transfer|sweep`: the paper's experiments from simulated images
// through extraction, tracking, the fit and the correction, over many seeds
// (experiment/experiment.h). A run is a command, not a test: K = 20 seeds take minutes.
#include <fmt/format.h>

#include <cstdio>
#include <memory>

#include "startrail/cli/commands.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/experiment/experiment.h"
#include "startrail/report/report_builder.h"

namespace startrail::cli {
namespace {

// Refuses an --out folder that the experiment could not replace (a foreign non-empty folder,
// a file, an unwritable parent) before seeds are run, not after (core/output_plan.h); the
// folder itself is written by write_experiment / write_sweep at the end.
void check_out_folder(const std::string& out, bool force) {
  OutputPlan check;
  check.add_folder("--out", out, force);
}

struct ExperimentArgs {
  int seeds = 20;
  std::uint64_t first_seed = 1;
  int frames = 0;
  int min_fit_points = 0;
  int max_fit_trajectories = 0;
  unsigned threads = 0;
  std::string out;
  bool quiet = false;
  bool force = false;
  bool no_attitude = false;
  std::vector<int> fit_trajectories;  // sweep
};

void add_common(CLI::App* cmd, ExperimentArgs& a, const std::string& default_out) {
  a.out = default_out;
  cmd->add_option("--seeds", a.seeds, "number of seeded data sets K")->capture_default_str();
  cmd->add_option("--first-seed", a.first_seed, "seed of the first data set")
      ->capture_default_str();
  cmd->add_option("--frames", a.frames, "frames per data set (0 = the preset's, 300)")
      ->capture_default_str();
  cmd->add_option("--min-fit-points", a.min_fit_points,
                  "fit on trajectories of at least this many points (0 = N)")
      ->capture_default_str();
  cmd->add_option("--threads", a.threads, "threads (0 = all cores)")->capture_default_str();
  cmd->add_option("--out", a.out,
                  "output folder, replaced as a whole at the end; an existing folder only if "
                  "it is empty or startrail wrote it (else --force)")
      ->capture_default_str();
  cmd->add_flag("--force", a.force,
                "let --out replace an existing non-empty folder that startrail did not write");
  cmd->add_flag("--quiet", a.quiet, "no progress lines");
}

ExperimentOptions options_of(const ExperimentArgs& a) {
  if (a.seeds < 1) throw Error("--seeds must be at least 1");
  if (a.frames < 0) throw Error("--frames must be >= 0");
  ExperimentOptions o;
  o.seeds = a.seeds;
  o.first_seed = a.first_seed;
  o.frames = a.frames;
  o.min_fit_points = a.min_fit_points;
  o.max_fit_trajectories = a.max_fit_trajectories;
  o.chain.threads = a.threads;
  o.attitude.enabled = !a.no_attitude;
  if (!a.quiet) o.progress = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  return o;
}

// The attitude before vs after correction (the paper's Tables 6–7); `where`: what it writes.
void add_attitude_flag(CLI::App* cmd, ExperimentArgs& a, const std::string& where) {
  cmd->add_flag(
      "--no-attitude", a.no_attitude,
      "skip the attitude before vs after correction (" + where +
          ": star identification once per data set and seed, the attitude re-estimated from "
          "the same stars for the uncorrected, each method's corrected and the true "
          "positions)");
}

std::string attitude_files(const ExperimentArgs& a) {
  return a.no_attitude ? "" : "table6.csv, table7.csv, ";
}

// report.html of the staging folder, named as --out in its commands; written before the
// folder is committed, so a failed report leaves no output at all.
BeforeCommit report_writer(const std::string& out) {
  return [out](const std::filesystem::path& staging) {
    report::write_report(staging, staging / "report.html", out);
  };
}

}  // namespace

void add_experiment_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "experiment",
      "The paper's experiments from simulated images: simulate -> extract -> track -> fit -> "
      "correct -> evaluate, over K seeds");
  cmd->require_subcommand(1);

  auto pa = std::make_shared<ExperimentArgs>();
  auto* paper = cmd->add_subcommand(
      "paper", "The paper's simulation (Tables 1-2): preset paper, N = 100, epsilon = 2 px");
  add_common(paper, *pa, "experiment-paper");
  add_attitude_flag(paper, *pa, "table6.csv, table7.csv");
  paper
      ->add_option("--max-fit-trajectories", pa->max_fit_trajectories,
                   "fit on at most this many (longest) trajectories (0 = all)")
      ->capture_default_str();
  paper->callback([pa] {
    check_out_folder(pa->out, pa->force);
    const ExperimentResult r = run_paper_experiment(options_of(*pa));
    write_experiment(r, pa->out, report_writer(pa->out), pa->force);
    std::fputs(r.to_text().c_str(), stdout);
    std::fputs(
        fmt::format("wrote {}/: table1.csv, table2.csv, {}summary.json, report.md, report.html\n",
                    pa->out, attitude_files(*pa))
            .c_str(),
        stdout);
  });

  auto ta = std::make_shared<ExperimentArgs>();
  auto* transfer = cmd->add_subcommand(
      "transfer",
      "The paper's real-data experiment (Tables 3-5): fit on paper-0702 (N = 120, epsilon = "
      "15 px), correct paper-0702 and paper-0712");
  add_common(transfer, *ta, "experiment-transfer");
  add_attitude_flag(transfer, *ta, "table6.csv, table7.csv");
  transfer->callback([ta] {
    check_out_folder(ta->out, ta->force);
    const ExperimentResult r = run_transfer_experiment(options_of(*ta));
    write_experiment(r, ta->out, report_writer(ta->out), ta->force);
    std::fputs(r.to_text().c_str(), stdout);
    std::fputs(fmt::format("wrote {}/: table3.csv, table4.csv, table5.csv, {}summary.json, "
                           "report.md, report.html\n",
                           ta->out, attitude_files(*ta))
                   .c_str(),
               stdout);
  });

  auto sa = std::make_shared<ExperimentArgs>();
  auto* sweep = cmd->add_subcommand(
      "sweep",
      "The paper experiment over noise levels (mean_peak 5, 15 dB; image_power 5 (paper), 20, "
      "40 dB) and numbers of fitted trajectories");
  add_common(sweep, *sa, "experiment-sweep");
  add_attitude_flag(sweep, *sa, "sweep.csv's attitude rows and columns");
  sweep
      ->add_option("--fit-trajectories", sa->fit_trajectories,
                   "numbers of fitted trajectories, 0 = all (default 6 10 20 0)")
      ->expected(1, 16);
  sweep->callback([sa] {
    check_out_folder(sa->out, sa->force);
    SweepOptions so;
    so.base = options_of(*sa);
    so.fit_trajectories = sa->fit_trajectories;
    for (int j : so.fit_trajectories)
      if (j < 0) throw Error("--fit-trajectories: numbers must be >= 0");
    const SweepResult r = run_sweep(so);
    write_sweep(r, sa->out, report_writer(sa->out), sa->force);
    std::fputs(r.to_text().c_str(), stdout);
    std::fputs(fmt::format("wrote {}/: sweep.csv, summary.json, report.md, report.html\n", sa->out)
                   .c_str(),
               stdout);
  });
}

}  // namespace startrail::cli
