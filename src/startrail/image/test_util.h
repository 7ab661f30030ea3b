#pragma once
// Helpers for the image tests: a fresh scratch folder per test.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace startrail::testing_util {

inline std::filesystem::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::filesystem::path dir = std::filesystem::path(::testing::TempDir()) / "startrail_image" /
                              (std::string(info->test_suite_name()) + "." + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace startrail::testing_util
