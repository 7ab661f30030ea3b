#include "startrail/core/atomic_output.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

#include "startrail/core/error.h"

namespace startrail {
namespace fs = std::filesystem;

namespace {

// ---- The list of temporaries alive in this process ------------------------------------
// A recursive mutex: a commit holds it across its renames (so an interrupt cannot remove a
// temporary half-way through) and unregisters inside that section.
std::recursive_mutex& registry_mutex() {
  static std::recursive_mutex m;
  return m;
}
std::vector<fs::path>& registry() {
  static std::vector<fs::path> r;
  return r;
}

fs::path absolute_normal(const fs::path& p) {
  std::error_code ec;
  fs::path a = fs::absolute(p, ec);
  return (ec ? p : a).lexically_normal();
}

// Creates a temporary with `create` while holding the registry lock, so an interrupt either
// sees it registered or it does not exist yet.
template <typename Create>
void create_registered(const fs::path& path, Create create) {
  std::lock_guard<std::recursive_mutex> lock(registry_mutex());
  registry().push_back(absolute_normal(path));
  try {
    create();
  } catch (...) {
    registry().pop_back();
    throw;
  }
}

void unregister(const fs::path& path) {
  std::lock_guard<std::recursive_mutex> lock(registry_mutex());
  const fs::path a = absolute_normal(path);
  auto& r = registry();
  for (auto it = r.begin(); it != r.end(); ++it)
    if (*it == a) {
      r.erase(it);
      return;
    }
}

bool is_inside(const fs::path& child, const fs::path& parent) {
  const fs::path rel = child.lexically_relative(parent);
  return !rel.empty() && *rel.begin() != "..";
}

// True if `path` is a registered temporary or lies inside one.
bool in_registered_temporary(const fs::path& path) {
  std::lock_guard<std::recursive_mutex> lock(registry_mutex());
  const fs::path a = absolute_normal(path);
  for (const auto& t : registry())
    if (is_inside(a, t)) return true;
  return false;
}

void remove_quietly(const fs::path& p) {
  // A worker may still be creating files in a folder being removed: retry a few times.
  for (int attempt = 0; attempt < 3; ++attempt) {
    std::error_code ec;
    fs::remove_all(p, ec);
    if (!ec) return;
  }
}

std::string temp_suffix() {
  static std::atomic<unsigned> counter{0};
  return fmt::format(".tmp-{}-{}", ::getpid(), counter++);
}

// "name.tmp-PID-N" (or a temporary nested in it, "name.tmp-PID-N.tmp-…") of `name` → PID,
// or 0 if `entry` is not such a name.
long temp_owner(const std::string& entry, const std::string& name) {
  const std::string prefix = name + ".tmp-";
  if (entry.size() <= prefix.size() || entry.compare(0, prefix.size(), prefix) != 0) return 0;
  std::size_t i = prefix.size();
  const std::size_t pid_begin = i;
  while (i < entry.size() && entry[i] >= '0' && entry[i] <= '9') ++i;
  const std::size_t pid_end = i;
  if (pid_end == pid_begin || pid_end - pid_begin > 9 || i >= entry.size() || entry[i] != '-')
    return 0;
  const std::size_t n_begin = ++i;
  while (i < entry.size() && entry[i] >= '0' && entry[i] <= '9') ++i;
  if (i == n_begin || (i < entry.size() && entry.compare(i, 5, ".tmp-") != 0)) return 0;
  return std::stol(entry.substr(pid_begin, pid_end - pid_begin));
}

// Removes temporaries of `target` left behind by processes that no longer run (killed by
// SIGKILL, power loss), or by an earlier process that had this process's id.
void remove_stale_temporaries(const fs::path& target) {
  if (in_registered_temporary(target)) return;  // inside our own staging: nothing stale
  fs::path parent = target.parent_path();
  if (parent.empty()) parent = ".";
  const std::string name = target.filename().string();
  std::error_code ec;
  fs::directory_iterator it(parent, ec);
  if (ec) return;
  std::vector<fs::path> stale;
  for (; it != fs::directory_iterator(); it.increment(ec)) {
    if (ec) break;
    const long pid = temp_owner(it->path().filename().string(), name);
    if (pid <= 0) continue;
    const bool dead = ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH;
    const bool ours_but_unknown = pid == ::getpid() && !in_registered_temporary(it->path());
    if (dead || ours_but_unknown) stale.push_back(it->path());
  }
  for (const auto& p : stale) remove_quietly(p);
}

std::string what_or(const std::string& what, const char* fallback) {
  return what.empty() ? std::string(fallback) : what;
}

// "a FIFO", "a character device", … for a path that exists and is not a regular file.
std::string describe_type(fs::file_type t) {
  switch (t) {
    case fs::file_type::directory:
      return "a folder";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::fifo:
      return "a FIFO (named pipe)";
    case fs::file_type::socket:
      return "a socket";
    case fs::file_type::symlink:
      return "a symbolic link";
    default:
      return "not a regular file";
  }
}

// The parent of `target` must be an existing, writable folder.
void check_parent_folder(const fs::path& target, const std::string& what, const fs::path& shown) {
  fs::path parent = target.parent_path();
  if (parent.empty()) parent = ".";
  std::error_code ec;
  const fs::file_status st = fs::status(parent, ec);
  if (st.type() == fs::file_type::directory) {
    if (::access(parent.c_str(), W_OK) != 0)
      throw Error(fmt::format("{} '{}': folder '{}' is not writable", what, shown.string(),
                              parent.string()));
    return;
  }
  if (fs::exists(st))
    throw Error(
        fmt::format("{} '{}': '{}' is not a folder", what, shown.string(), parent.string()));
  // Find the first part of the path that exists: a file there is the real problem.
  for (fs::path up = parent.parent_path(); !up.empty() && up != up.parent_path();
       up = up.parent_path()) {
    const fs::file_status s = fs::status(up, ec);
    if (!fs::exists(s)) continue;
    if (s.type() != fs::file_type::directory)
      throw Error(fmt::format("{} '{}': '{}' is not a folder", what, shown.string(), up.string()));
    break;
  }
  throw Error(
      fmt::format("{} '{}': folder '{}' does not exist", what, shown.string(), parent.string()));
}

// The target of an output file must be absent or a regular file.
void check_replaceable_file(const fs::path& resolved, const std::string& what,
                            const fs::path& shown) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(resolved, ec);
  if (!fs::exists(st) || st.type() == fs::file_type::regular) return;
  const std::string via = resolved == shown
                              ? std::string()
                              : fmt::format(" (the link points to '{}')", resolved.string());
  throw Error(fmt::format("{} '{}' is {}{}; startrail only ever replaces regular files", what,
                          shown.string(), describe_type(st.type()), via));
}

bool holds_marker_or_empty(const fs::path& dir, std::size_t& entries, std::string& example) {
  entries = 0;
  bool marker = false;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n == kOutputMarker) marker = true;
    if (entries == 0) example = n;
    ++entries;
  }
  return marker || entries == 0;
}

void check_replaceable_folder(const fs::path& resolved, const AtomicDirectoryOptions& o,
                              const std::string& what, const fs::path& shown) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(resolved, ec);
  if (!fs::exists(st)) return;
  if (st.type() != fs::file_type::directory)
    throw Error(fmt::format("{} '{}' exists and is {}, not a folder", what, shown.string(),
                            describe_type(st.type())));
  const fs::path here = absolute_normal(fs::current_path(ec));
  const fs::path canon = absolute_normal(fs::weakly_canonical(resolved, ec));
  if (is_inside(here, canon))
    throw Error(
        fmt::format("{} '{}' is the current folder or holds it; it cannot be replaced: "
                    "choose another folder",
                    what, shown.string()));
  std::size_t entries = 0;
  std::string example;
  if (!o.force && !holds_marker_or_empty(resolved, entries, example))
    throw Error(fmt::format(
        "{} '{}' already exists and holds {} entr{} that startrail did not write (e.g. '{}'); "
        "it would be replaced as a whole: choose another folder, empty it, or use --force",
        what, shown.string(), entries, entries == 1 ? "y" : "ies", example));
}

}  // namespace

// ---- Interrupts ---------------------------------------------------------------------------

void install_interrupt_cleanup() {
  static std::once_flag once;
  std::call_once(once, [] {
    sigset_t set;
    sigemptyset(&set);
    for (int s : {SIGINT, SIGTERM, SIGHUP, SIGQUIT}) sigaddset(&set, s);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::thread([set] {
      int sig = 0;
      while (sigwait(&set, &sig) != 0) {
      }
      // Hold the lock to the end: no temporary can be created or committed meanwhile.
      registry_mutex().lock();
      for (const auto& p : registry()) remove_quietly(p);
      ::signal(sig, SIG_DFL);
      sigset_t one;
      sigemptyset(&one);
      sigaddset(&one, sig);
      pthread_sigmask(SIG_UNBLOCK, &one, nullptr);
      ::raise(sig);
      std::_Exit(128 + sig);  // not reached: the default action ends the process
    }).detach();
  });
}

// ---- Paths --------------------------------------------------------------------------------

fs::path resolve_output_path(const fs::path& target) {
  fs::path p = target;
  for (int hops = 0; hops < 40; ++hops) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec))) return p;
    fs::path link = fs::read_symlink(p, ec);
    if (ec) return p;
    p = link.is_absolute() ? link : (p.parent_path() / link).lexically_normal();
  }
  throw Error(fmt::format("output '{}': too many levels of symbolic links", target.string()));
}

void check_output_file(const fs::path& target, const std::string& what) {
  const std::string w = what_or(what, "output");
  const fs::path resolved = resolve_output_path(target);
  check_replaceable_file(resolved, w, target);
  check_parent_folder(resolved, w, target);
}

// ---- AtomicFile ---------------------------------------------------------------------------

AtomicFile::AtomicFile(fs::path target, std::string what)
    : target_(std::move(target)), what_(what_or(what, "output")) {
  if (target_ == "-") {
    to_stdout_ = true;
    const fs::path base = fs::temp_directory_path() / "startrail-stdout";
    remove_stale_temporaries(base);
    temp_ = base;
  } else {
    const fs::path shown = target_;
    target_ = resolve_output_path(target_);
    check_replaceable_file(target_, what_, shown);
    check_parent_folder(target_, what_, shown);
    remove_stale_temporaries(target_);
    temp_ = target_;
  }
  temp_ += temp_suffix();
  create_registered(temp_, [&] {
    const int fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0)
      throw Error(fmt::format("{} '{}': cannot create '{}': {}", what_,
                              to_stdout_ ? "-" : target_.string(), temp_.string(),
                              std::strerror(errno)));
    ::close(fd);
  });
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    if (stream_.is_open()) stream_.close();
    std::error_code ec;
    fs::remove(temp_, ec);
    unregister(temp_);
  }
}

std::ofstream& AtomicFile::stream() {
  if (!stream_.is_open()) {
    stream_.open(temp_, std::ios::out | std::ios::trunc | std::ios::binary);
    if (!stream_) throw Error(fmt::format("cannot open '{}' for writing", temp_.string()));
  }
  return stream_;
}

void AtomicFile::commit() {
  if (committed_) return;
  const std::string shown = to_stdout_ ? std::string("-") : target_.string();
  if (stream_.is_open()) {
    stream_.flush();
    if (!stream_) throw Error(fmt::format("write error on '{}'", shown));
    stream_.close();
    if (stream_.fail()) throw Error(fmt::format("write error on '{}'", shown));
  }
  if (to_stdout_) {
    std::FILE* in = std::fopen(temp_.c_str(), "rb");
    if (!in) throw Error(fmt::format("cannot read back '{}'", temp_.string()));
    char buf[1 << 16];
    std::size_t n = 0;
    bool ok = true;
    while ((n = std::fread(buf, 1, sizeof buf, in)) > 0)
      if (std::fwrite(buf, 1, n, stdout) != n) {
        ok = false;
        break;
      }
    std::fclose(in);
    if (std::fflush(stdout) != 0 || !ok) throw Error("write error on standard output");
    std::error_code ec;
    fs::remove(temp_, ec);
    unregister(temp_);
    committed_ = true;
    return;
  }
  std::lock_guard<std::recursive_mutex> lock(registry_mutex());
  // Checked again: the target may have changed while the work ran.
  check_replaceable_file(target_, what_, target_);
  std::error_code ec;
  const fs::file_status old = fs::status(target_, ec);
  if (fs::is_regular_file(old)) fs::permissions(temp_, old.permissions(), ec);
  fs::rename(temp_, target_, ec);
  if (ec)
    throw Error(fmt::format("cannot move '{}' into place: {}", target_.string(), ec.message()));
  unregister(temp_);
  committed_ = true;
}

// ---- AtomicDirectory ----------------------------------------------------------------------

AtomicDirectory::AtomicDirectory(fs::path target, AtomicDirectoryOptions options)
    : target_(std::move(target)), options_(std::move(options)) {
  options_.what = what_or(options_.what, "output folder");
  const std::string& what = options_.what;
  // "out/" names the folder "out": drop a trailing separator.
  if (!target_.has_filename()) target_ = target_.parent_path();
  if (target_.empty() || target_ == "-")
    throw Error(
        fmt::format("{} '{}': give a folder name ('-', standard output, is only for CSV "
                    "outputs)",
                    what, target_.string()));
  const fs::path shown = target_;
  target_ = resolve_output_path(target_);
  if (target_.filename() == "." || target_.filename() == ".." || target_ == target_.root_path())
    throw Error(
        fmt::format("{} '{}' cannot be replaced: choose a folder by name", what, shown.string()));
  check_replaceable_folder(target_, options_, what, shown);
  check_parent_folder(target_, what, shown);
  remove_stale_temporaries(target_);
  temp_ = target_;
  temp_ += temp_suffix();
  create_registered(temp_, [&] {
    std::error_code ec;
    if (!fs::create_directory(temp_, ec) || ec)
      throw Error(fmt::format("{} '{}': cannot create folder '{}': {}", what, shown.string(),
                              temp_.string(), ec.message()));
  });
  std::ofstream marker(temp_ / kOutputMarker);
  marker << "This folder was written by startrail as a whole; a later startrail run may "
            "replace it.\n";
  if (!marker) throw Error(fmt::format("cannot write into '{}'", temp_.string()));
}

AtomicDirectory::~AtomicDirectory() {
  if (!committed_) {
    remove_quietly(temp_);
    unregister(temp_);
  }
}

void AtomicDirectory::commit() {
  if (committed_) return;
  std::lock_guard<std::recursive_mutex> lock(registry_mutex());
  check_replaceable_folder(target_, options_, options_.what, target_);
  std::error_code ec;
  if (fs::exists(fs::symlink_status(target_, ec))) {
    fs::path old = target_;
    old += temp_suffix();
    registry().push_back(absolute_normal(old));
    fs::rename(target_, old, ec);
    if (ec) {
      unregister(old);
      throw Error(fmt::format("cannot replace '{}': {}", target_.string(), ec.message()));
    }
    fs::rename(temp_, target_, ec);
    if (ec) {
      const std::string why = ec.message();
      fs::rename(old, target_, ec);
      unregister(old);
      throw Error(fmt::format("cannot move '{}' into place: {}", target_.string(), why));
    }
    remove_quietly(old);
    unregister(old);
  } else {
    fs::rename(temp_, target_, ec);
    if (ec)
      throw Error(fmt::format("cannot move '{}' into place: {}", target_.string(), ec.message()));
  }
  unregister(temp_);
  committed_ = true;
}

}  // namespace startrail
