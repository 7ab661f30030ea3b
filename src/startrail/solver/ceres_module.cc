// Finds and loads libstartrail_ceres.so (solver/ceres/ceres_problem.cc) on first use; the
// search order is documented in least_squares.h.
#include <dlfcn.h>
#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <system_error>

#include "startrail/core/error.h"
#include "startrail/solver/least_squares.h"

#ifndef STARTRAIL_MODULE_FROM_EXE_DIR
#define STARTRAIL_MODULE_FROM_EXE_DIR "../lib/startrail"
#endif
#ifndef STARTRAIL_MODULE_BUILD_DIR
#define STARTRAIL_MODULE_BUILD_DIR ""
#endif
#ifndef STARTRAIL_MODULE_INSTALL_DIR
#define STARTRAIL_MODULE_INSTALL_DIR ""
#endif

namespace startrail::least_squares {
namespace {

constexpr const char* kModuleFile = "libstartrail_ceres.so";
constexpr const char* kModuleEnv = "STARTRAIL_CERES_MODULE";
constexpr const char* kWhat = "the kinematic fit's solver (Ceres) module";

StartrailCeresCreateProblem module_entry() {
  static StartrailCeresCreateProblem entry = nullptr;
  static std::string error;
  static std::once_flag once;
  std::call_once(once, [] {
    try {
      const std::vector<std::string> paths = ceres_module_candidates();
      void* handle = open_first_module(paths, kWhat);
      entry = reinterpret_cast<StartrailCeresCreateProblem>(
          dlsym(handle, STARTRAIL_CERES_CREATE_PROBLEM));
      if (!entry)
        error = fmt::format("{} has no function {}", kWhat, STARTRAIL_CERES_CREATE_PROBLEM);
    } catch (const Error& e) {
      error = fmt::format("{}\n(set {} to the module's path)", e.what(), kModuleEnv);
    }
  });
  if (!entry) throw Error(error);
  return entry;
}

}  // namespace

std::vector<std::string> ceres_module_candidates() {
  if (const char* env = std::getenv(kModuleEnv); env && *env) return {env};
  std::vector<std::string> out;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path dir = exe.parent_path();
    out.push_back((dir / kModuleFile).string());
    out.push_back((dir / STARTRAIL_MODULE_FROM_EXE_DIR / kModuleFile).lexically_normal().string());
  }
  for (const char* dir : {STARTRAIL_MODULE_BUILD_DIR, STARTRAIL_MODULE_INSTALL_DIR})
    if (*dir) out.push_back((std::filesystem::path(dir) / kModuleFile).string());
  return out;
}

void* open_first_module(const std::vector<std::string>& paths, const std::string& what) {
  std::string tried;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (!std::filesystem::exists(p, ec)) {
      tried += fmt::format("\n  {}: no such file", p);
      continue;
    }
    if (void* handle = dlopen(p.c_str(), RTLD_NOW | RTLD_LOCAL)) return handle;
    const char* e = dlerror();
    tried += fmt::format("\n  {}: {}", p, e ? e : "cannot be loaded");
  }
  if (paths.empty()) tried = " (no path to try)";
  throw Error(fmt::format("{} cannot be loaded; tried:{}", what, tried));
}

void load_ceres_module() { module_entry(); }

std::unique_ptr<Problem> make_ceres_problem(EvaluationCallback* callback) {
  Problem* p = module_entry()(kModuleInterfaceVersion, callback);
  if (!p)
    throw Error(
        fmt::format("{} was built for another version of startrail (interface version "
                    "{} expected); rebuild it",
                    kWhat, kModuleInterfaceVersion));
  return std::unique_ptr<Problem>(p);
}

}  // namespace startrail::least_squares
