// libFuzzer target: the TIFF reader (takes a path). Differential: the direct reader
// (image/tiff_direct.h) and the libtiff reader must agree on every input — the same pixels
// bit for bit, bit depth and saturation, or the same Error — unless the direct reader
// declines it.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "fuzz/fuzz_input.h"
#include "startrail/core/error.h"
#include "startrail/image/image_io_detail.h"
#include "startrail/image/tiff_direct.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = startrail::fuzz::write_temp_input("tiff", data, size);
  startrail::Image direct;
  bool took = false;
  std::string direct_error, ref_error;
  try {
    took = startrail::detail::read_tiff_direct(path, data, size, direct);
  } catch (const startrail::Error& e) {
    direct_error = e.what();
  }
  startrail::Image ref;
  try {
    ref = startrail::detail::read_tiff_libtiff(path, data, size);
  } catch (const startrail::Error& e) {
    ref_error = e.what();
  }
  if (!direct_error.empty()
          ? direct_error != ref_error
          : took && (!ref_error.empty() || !startrail::fuzz::same_pixels(direct, ref))) {
    std::fprintf(stderr, "direct and libtiff TIFF readers disagree: '%s' vs '%s'\n",
                 direct_error.c_str(), ref_error.c_str());
    std::abort();
  }
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::detail::read_tiff(path));
  return 0;
}
