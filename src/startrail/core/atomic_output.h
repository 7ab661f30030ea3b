#pragma once
// Outputs that appear whole or not at all: write to a temporary name beside the target,
// then rename into place on commit(). Destroyed without commit(), the temporary is removed.
#include <filesystem>
#include <fstream>
#include <string>

namespace startrail {

// A single output file. Use stream() (text) or path() (for libraries that open files
// themselves, e.g. cfitsio, libpng), then commit().
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Text stream on the temporary file, opened on first use.
  std::ofstream& stream();
  // The temporary path to write to.
  const std::filesystem::path& path() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  // Flushes, checks for write errors and renames onto the target. Throws Error on failure.
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  std::ofstream stream_;
  bool committed_ = false;
};

// A whole output folder: files are written into a temporary sibling folder, which replaces
// the target on commit(). An existing target folder is replaced only on commit().
class AtomicDirectory {
 public:
  explicit AtomicDirectory(std::filesystem::path target);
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
  bool committed_ = false;
};

}  // namespace startrail
