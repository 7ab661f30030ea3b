// libFuzzer target: the FITS reader (cfitsio; takes a path).
#include "fuzz/fuzz_input.h"
#include "startrail/core/error.h"
#include "startrail/image/image_io_detail.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = startrail::fuzz::write_temp_input("fits", data, size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::detail::read_fits(path));
  return 0;
}
