// libFuzzer target: the text star catalogs (Hipparcos hip_main.dat and catalog CSV).
#include <string>

#include "fuzz/fuzz_input.h"
#include "startrail/catalog/text_readers.h"
#include "startrail/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::parse_hip_main(text, "fuzz-input"));
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::parse_catalog_csv(text, "fuzz-input", 2000.0));
  return 0;
}
