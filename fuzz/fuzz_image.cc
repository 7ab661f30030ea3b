// libFuzzer target: the image readers (FITS, PNG, TIFF, JPEG, PNM) through read_image, which
// picks the format by content. Bad input must end in startrail::Error.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The readers take a path (cfitsio, libtiff open files themselves): one scratch file per
  // process, rewritten for each input.
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("startrail_fuzz_image_" + std::to_string(::getpid()) + ".img");
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    (void)startrail::read_image(path);
  } catch (const startrail::Error&) {
  }
  return 0;
}
