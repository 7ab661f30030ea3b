#pragma once
// Helpers for the image tests: a fresh scratch folder per test, unique to this process (so
// Release and sanitizer runs of the same tests can run at the same time), removed at exit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace startrail::testing_util {

inline std::filesystem::path process_scratch_root() {
  return std::filesystem::path(::testing::TempDir()) /
         ("startrail_image_" + std::to_string(::getpid()));
}

class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(process_scratch_root(), ec);
  }
};

inline const bool kScratchCleanupRegistered =
    (::testing::AddGlobalTestEnvironment(new ScratchCleanup), true);

inline std::filesystem::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir =
      process_scratch_root() / (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace startrail::testing_util
