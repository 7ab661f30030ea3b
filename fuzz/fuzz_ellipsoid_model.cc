// libFuzzer target: the ellipsoid model JSON reader (EllipsoidModel::load, takes a path).
#include "fuzz/fuzz_input.h"
#include "startrail/core/error.h"
#include "startrail/correct/ellipsoid_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = startrail::fuzz::write_temp_input("ellipsoid_model", data, size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::EllipsoidModel::load(path));
  return 0;
}
