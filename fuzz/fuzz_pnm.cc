// libFuzzer target: the PNM reader, from bytes in memory (the path only names the input).
#include <vector>

#include "fuzz/fuzz_input.h"
#include "startrail/core/error.h"
#include "startrail/image/image_io_detail.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<std::uint8_t> bytes(data, data + size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::detail::read_pnm("fuzz-input", bytes));
  return 0;
}
