// libFuzzer target: the scenario JSON reader (load_scenario, which takes a path).
#include "fuzz/fuzz_input.h"
#include "startrail/core/error.h"
#include "startrail/simulate/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = startrail::fuzz::write_temp_input("scenario", data, size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::load_scenario(path));
  return 0;
}
