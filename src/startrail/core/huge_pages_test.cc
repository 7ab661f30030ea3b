#include "startrail/core/huge_pages.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace startrail {
namespace {

std::string read_text(const char* path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// kB of anonymous memory in huge pages (/proc/self/smaps_rollup), -1 if unknown.
long anon_huge_kb() {
  const std::string s = read_text("/proc/self/smaps_rollup");
  const auto at = s.find("AnonHugePages:");
  if (at == std::string::npos) return -1;
  return std::strtol(s.c_str() + at + 14, nullptr, 10);
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizerAllocator = true;
#else
constexpr bool kSanitizerAllocator = false;
#endif

TEST(HugePages, AFrameBufferWrittenAfterSetupIsInHugePages) {
  if (kSanitizerAllocator) GTEST_SKIP() << "AddressSanitizer has its own allocator";
  const std::string mode = read_text("/sys/kernel/mm/transparent_hugepage/enabled");
  if (mode.empty() || mode.find("[never]") != std::string::npos)
    GTEST_SKIP() << "transparent huge pages are off on this machine";
  const long before = anon_huge_kb();
  if (before < 0) GTEST_SKIP() << "no /proc/self/smaps_rollup";
  ASSERT_TRUE(use_huge_pages_for_heap(std::size_t{64} << 20));
  // A 1024² float image and a 16-bit file's bytes, written once as a reader does.
  std::vector<float> image(1024 * 1024, 1.0f);
  std::vector<unsigned char> bytes(2 << 20, 7);
  // All of their 6 MB (they span 4 huge pages from the first: the heap's top starts at one).
  EXPECT_GE(anon_huge_kb() - before, 6144);
  EXPECT_EQ(image[12345] + static_cast<float>(bytes[54321]), 8.0f);
}

}  // namespace
}  // namespace startrail
