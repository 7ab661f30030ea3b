#pragma once
// Outputs that appear whole or not at all, and that never destroy what they must not.
//
// AtomicFile / AtomicDirectory write to a temporary sibling of the target
// (`<name>.tmp-<pid>-<n>`) and rename it into place on commit(); destroyed without commit(),
// the temporary is removed. The rules every output obeys (checked in the constructor, i.e.
// before any work, and again just before the rename):
//  - only a regular file (or nothing) is ever replaced: a device node, FIFO, socket or
//    folder given as an output file is refused (Error), never touched;
//  - a symlink given as an output is written through: the file it points to is replaced
//    atomically and the link itself stays;
//  - "-" as an AtomicFile target means standard output: the text is staged in a temporary
//    file and copied to stdout on commit() (only for text outputs: CSV);
//  - an output folder replaces an existing folder only if that folder is empty or was made by
//    startrail (it holds the marker file kOutputMarker), unless force is set;
//  - the parent folder must exist, be a folder, and be writable (the temporary is created in
//    the constructor, which proves it);
//  - every temporary is registered: install_interrupt_cleanup() (called first thing in
//    main) removes them all on SIGINT/SIGTERM/SIGHUP/SIGQUIT before the signal kills the
//    process, and each constructor removes stale temporaries of its target left by a process
//    that no longer runs.
// Several outputs of one command that must appear together: see core/output_plan.h.
#include <filesystem>
#include <fstream>
#include <string>

namespace startrail {

// File put in every folder startrail writes as a whole (AtomicDirectory), so a later run may
// replace that folder without --force.
inline constexpr const char* kOutputMarker = ".startrail-output";

// Blocks the termination signals in the calling thread (and so in every thread it starts
// later) and starts a thread that waits for them: on a signal it removes every registered
// temporary, then re-raises the signal with its default action (the exit status shows the
// signal, e.g. 130 for SIGINT). Call first thing in main(), before any thread is started.
// Idempotent.
void install_interrupt_cleanup();

// Where an output file is really written: a symlink is followed to the file it names
// (relative links relative to the link's folder); anything else is returned unchanged.
std::filesystem::path resolve_output_path(const std::filesystem::path& target);

// Throws Error unless `target` could be replaced by a file: it is absent or a regular file
// (after following symlinks), and its parent is an existing, writable folder. `what` names
// the output in messages (e.g. "--out"); empty: "output".
void check_output_file(const std::filesystem::path& target, const std::string& what = {});

// A single output file. Use stream() (text) or path() (for libraries that open files
// themselves, e.g. cfitsio, libpng), then commit().
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target, std::string what = {});
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Text stream on the temporary file, opened on first use.
  std::ofstream& stream();
  // The temporary path to write to (exists, empty, from the constructor on).
  const std::filesystem::path& path() const { return temp_; }
  // The file that commit() replaces (a symlink target already resolved; "-" for stdout).
  const std::filesystem::path& target() const { return target_; }
  bool to_stdout() const { return to_stdout_; }
  // Flushes, checks for write errors and renames onto the target (or copies to stdout).
  // Throws Error on failure; the temporary is then removed by the destructor.
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  std::string what_;
  std::ofstream stream_;
  bool to_stdout_ = false;
  bool committed_ = false;
};

struct AtomicDirectoryOptions {
  // Replace an existing non-empty folder even if startrail did not make it (--force).
  bool force = false;
  // Names the output in messages, e.g. "--overlay" (empty: "output folder").
  std::string what;
};

// A whole output folder: files are written into a temporary sibling folder, which replaces
// the target on commit(). An existing target folder is replaced only on commit().
class AtomicDirectory {
 public:
  explicit AtomicDirectory(std::filesystem::path target, AtomicDirectoryOptions options = {});
  ~AtomicDirectory();
  AtomicDirectory(const AtomicDirectory&) = delete;
  AtomicDirectory& operator=(const AtomicDirectory&) = delete;

  // Path of a file inside the temporary folder.
  std::filesystem::path file(const std::string& name) const { return temp_ / name; }
  const std::filesystem::path& path() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  AtomicDirectoryOptions options_;
  bool committed_ = false;
};

}  // namespace startrail
