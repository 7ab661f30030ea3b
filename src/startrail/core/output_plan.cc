#include "startrail/core/output_plan.h"

#include <fmt/format.h>

#include <system_error>

#include "startrail/core/error.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {

fs::path canonical_or_normal(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(fs::absolute(p, ec), ec);
  return ec ? fs::absolute(p).lexically_normal() : c;
}

// child == parent or child inside parent.
bool within(const fs::path& child, const fs::path& parent) {
  const fs::path rel = child.lexically_relative(parent);
  return !rel.empty() && *rel.begin() != "..";
}

bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  const bool eq = fs::equivalent(a, b, ec);
  return (!ec && eq) || a == b;
}

}  // namespace

void OutputPlan::add_input(const fs::path& input) {
  if (input.empty() || input == "-") return;
  std::error_code ec;
  const fs::file_status st = fs::status(input, ec);
  if (!fs::exists(st)) return;
  inputs_.push_back({input, canonical_or_normal(input), fs::is_directory(st)});
}

void OutputPlan::check_against_outputs(const std::string& option, const fs::path& shown,
                                       const fs::path& canonical, bool folder) const {
  for (const auto& o : outputs_) {
    if (canonical == o.canonical)
      throw Error(fmt::format("{} '{}' is also given as {} ('{}'): every output needs its own name",
                              option, shown.string(), o.option, o.path.string()));
    if (o.folder && within(canonical, o.canonical))
      throw Error(
          fmt::format("{} '{}' lies inside the folder of {} ('{}'), which is replaced as a "
                      "whole: choose a path outside it",
                      option, shown.string(), o.option, o.path.string()));
    if (folder && within(o.canonical, canonical))
      throw Error(
          fmt::format("{} '{}' holds the output of {} ('{}') and is replaced as a whole: "
                      "choose a folder that does not hold it",
                      option, shown.string(), o.option, o.path.string()));
  }
}

fs::path OutputPlan::add_file(const std::string& option, const fs::path& target,
                              bool allow_stdout) {
  if (target.empty()) throw Error(fmt::format("{}: an output file name is required", option));
  if (target == "-") {
    if (!allow_stdout)
      throw Error(
          fmt::format("{} -: standard output is only for CSV outputs; give a file name", option));
    if (stdout_used_)
      throw Error(fmt::format("{} -: standard output is already taken by another output", option));
    stdout_used_ = true;
    files_.push_back(std::make_unique<AtomicFile>(target, option));
    return files_.back()->path();
  }
  const fs::path canonical = canonical_or_normal(resolve_output_path(target));
  for (const auto& in : inputs_) {
    if (same_file(canonical, in.canonical))
      throw Error(fmt::format(
          "{} '{}' is an input of this command{}: writing it would destroy "
          "the input; choose another name",
          option, target.string(),
          in.path == target ? std::string() : fmt::format(" ('{}')", in.path.string())));
  }
  check_against_outputs(option, target, canonical, false);
  files_.push_back(std::make_unique<AtomicFile>(target, option));
  outputs_.push_back({option, target, canonical, false});
  return files_.back()->path();
}

fs::path OutputPlan::add_folder(const std::string& option, const fs::path& target, bool force) {
  fs::path t = target;
  if (!t.empty() && !t.has_filename()) t = t.parent_path();
  if (t.empty()) throw Error(fmt::format("{}: an output folder name is required", option));
  const fs::path canonical = canonical_or_normal(resolve_output_path(t));
  for (const auto& in : inputs_) {
    if (same_file(canonical, in.canonical) || within(in.canonical, canonical))
      throw Error(fmt::format(
          "{} '{}' {} the input '{}' of this command; the folder is replaced as a whole, which "
          "would delete the input: choose another folder",
          option, target.string(), same_file(canonical, in.canonical) ? "is" : "holds",
          in.path.string()));
  }
  check_against_outputs(option, target, canonical, true);
  AtomicDirectoryOptions o;
  o.force = force;
  o.what = option;
  folders_.push_back(std::make_unique<AtomicDirectory>(t, o));
  outputs_.push_back({option, target, canonical, true});
  return folders_.back()->path();
}

void OutputPlan::commit() {
  for (auto& d : folders_) d->commit();
  for (auto& f : files_)
    if (!f->to_stdout()) f->commit();
  for (auto& f : files_)
    if (f->to_stdout()) f->commit();
}

}  // namespace startrail
