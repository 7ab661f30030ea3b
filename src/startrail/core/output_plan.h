#pragma once
// The outputs of one command, checked together before the work starts and committed together
// after it succeeded (core/atomic_output.h gives each output's own rules):
//  - no output is an input of the command: not the same file (same inode, so also through a
//    symlink or hard link), and no output folder is an input folder or holds an input;
//  - no output is given twice, and no output file lies inside an output folder (which is
//    replaced as a whole);
//  - every output is staged (its temporary exists) before the work, so an unwritable output
//    fails before any frame is processed, and commit() moves them all into place at the end:
//    a command that fails leaves none of its outputs.
//
//   OutputPlan plan;
//   plan.add_input(points_csv);
//   const auto out = plan.add_file("--out", args.out, /*allow_stdout=*/true);
//   const auto trail = plan.add_file("--trail", args.trail);
//   ... write to `out` and `trail` (the staging paths) ...
//   plan.commit();
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "startrail/core/atomic_output.h"

namespace startrail {

class OutputPlan {
 public:
  // An input of the command: a file or a folder (missing paths are ignored).
  void add_input(const std::filesystem::path& input);
  // Reserves an output file and returns the staging path to write it to. `option` is the
  // option the user typed (e.g. "--out"), used in messages. allow_stdout: "-" means standard
  // output (text outputs only).
  std::filesystem::path add_file(const std::string& option, const std::filesystem::path& target,
                                 bool allow_stdout = false);
  // Reserves an output folder and returns the staging folder to write into. force: replace a
  // non-empty folder startrail did not make (--force).
  std::filesystem::path add_folder(const std::string& option, const std::filesystem::path& target,
                                   bool force = false);
  // Moves every output into place (folders first, then files; stdout last).
  void commit();

 private:
  struct Input {
    std::filesystem::path path, canonical;
    bool folder = false;
  };
  struct Output {
    std::string option;
    std::filesystem::path path, canonical;
    bool folder = false;
  };
  void check_against_outputs(const std::string& option, const std::filesystem::path& shown,
                             const std::filesystem::path& canonical, bool folder) const;
  std::vector<Input> inputs_;
  std::vector<Output> outputs_;
  std::vector<std::unique_ptr<AtomicDirectory>> folders_;
  std::vector<std::unique_ptr<AtomicFile>> files_;
  bool stdout_used_ = false;
};

}  // namespace startrail
