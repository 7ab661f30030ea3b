// libFuzzer target: the Stellarium binary star catalog reader, from bytes in memory.
#include <vector>

#include "fuzz/fuzz_input.h"
#include "startrail/catalog/stellarium_reader.h"
#include "startrail/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<unsigned char> bytes(data, data + size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::parse_stellarium(bytes, "fuzz-input"));
  return 0;
}
