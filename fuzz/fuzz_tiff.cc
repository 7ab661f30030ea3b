// libFuzzer target: the TIFF reader (libtiff; takes a path).
#include "fuzz/fuzz_input.h"
#include "startrail/core/error.h"
#include "startrail/image/image_io_detail.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = startrail::fuzz::write_temp_input("tiff", data, size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::detail::read_tiff(path));
  return 0;
}
