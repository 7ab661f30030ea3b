#include "startrail/core/atomic_output.h"

#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <system_error>

#include "startrail/core/error.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {
std::string temp_suffix() {
  static std::atomic<unsigned> counter{0};
  return fmt::format(".tmp-{}-{}", ::getpid(), counter++);
}

void check_parent_writable(const fs::path& target) {
  fs::path parent = target.parent_path();
  if (parent.empty()) parent = ".";
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) {
    throw Error(fmt::format("cannot write '{}': folder '{}' does not exist", target.string(),
                            parent.string()));
  }
  if (::access(parent.c_str(), W_OK) != 0) {
    throw Error(fmt::format("cannot write '{}': folder '{}' is not writable", target.string(),
                            parent.string()));
  }
}
}  // namespace

AtomicFile::AtomicFile(fs::path target) : target_(std::move(target)) {
  check_parent_writable(target_);
  temp_ = target_;
  temp_ += temp_suffix();
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    if (stream_.is_open()) stream_.close();
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

std::ofstream& AtomicFile::stream() {
  if (!stream_.is_open()) {
    stream_.open(temp_, std::ios::out | std::ios::trunc);
    if (!stream_) throw Error(fmt::format("cannot open '{}' for writing", temp_.string()));
  }
  return stream_;
}

void AtomicFile::commit() {
  if (stream_.is_open()) {
    stream_.flush();
    if (!stream_) throw Error(fmt::format("write error on '{}'", target_.string()));
    stream_.close();
  }
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) {
    throw Error(fmt::format("cannot move '{}' into place: {}", target_.string(), ec.message()));
  }
  committed_ = true;
}

AtomicDirectory::AtomicDirectory(fs::path target) : target_(std::move(target)) {
  // "out/" names the folder "out": drop a trailing separator.
  if (!target_.has_filename()) target_ = target_.parent_path();
  check_parent_writable(target_);
  std::error_code ec;
  if (fs::exists(target_, ec) && !fs::is_directory(target_, ec)) {
    throw Error(fmt::format("output '{}' exists and is not a folder", target_.string()));
  }
  temp_ = target_;
  temp_ += temp_suffix();
  if (!fs::create_directory(temp_, ec) || ec) {
    throw Error(fmt::format("cannot create folder '{}': {}", temp_.string(), ec.message()));
  }
}

AtomicDirectory::~AtomicDirectory() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(temp_, ec);
  }
}

void AtomicDirectory::commit() {
  std::error_code ec;
  if (fs::exists(target_, ec)) {
    fs::path old = target_;
    old += temp_suffix();
    fs::rename(target_, old, ec);
    if (ec) throw Error(fmt::format("cannot replace '{}': {}", target_.string(), ec.message()));
    fs::rename(temp_, target_, ec);
    if (ec) {
      fs::rename(old, target_, ec);
      throw Error(fmt::format("cannot move '{}' into place", target_.string()));
    }
    fs::remove_all(old, ec);
  } else {
    fs::rename(temp_, target_, ec);
    if (ec) {
      throw Error(fmt::format("cannot move '{}' into place: {}", target_.string(), ec.message()));
    }
  }
  committed_ = true;
}

}  // namespace startrail
