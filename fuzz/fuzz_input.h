#pragma once
// Shared by the libFuzzer targets: the input as a per-process temporary file (for readers
// that take only a path), and the one exception type that is an expected outcome.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include "startrail/image/image.h"

namespace startrail::fuzz {

// The same pixels bit for bit, bit depth and saturation (what a direct reader and its
// library reference must agree on).
inline bool same_pixels(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height && a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), 4 * a.data.size()) == 0 &&
         a.info.bit_depth == b.info.bit_depth &&
         std::memcmp(&a.info.saturation, &b.info.saturation, sizeof(double)) == 0;
}

// A file in the temporary folder named after the target and this process, rewritten with
// each input (libFuzzer's -jobs/-workers run several processes side by side).
inline std::filesystem::path write_temp_input(const char* target, const std::uint8_t* data,
                                              std::size_t size) {
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      (std::string("startrail_fuzz_") + target + "_" + std::to_string(::getpid()));
  // Removed first: truncating a file makes ext4 flush it on close (auto_da_alloc), which
  // cost ~4 ms per input (260 executions/s instead of thousands).
  std::error_code ec;
  std::filesystem::remove(path, ec);
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace startrail::fuzz

// Every target: startrail::Error (bad input, reported to the user) is the expected way to
// refuse an input and is caught; any other exception escapes and libFuzzer reports it as a
// crash, as it does sanitizer reports, allocations above -malloc_limit_mb and timeouts.
#define STARTRAIL_FUZZ_EXPECTED_ERRORS(body) \
  try {                                      \
    body;                                    \
  } catch (const startrail::Error&) {        \
  }
