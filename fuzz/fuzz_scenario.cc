// libFuzzer target: scenario JSON (startrail.scenario v1) and the Stellarium catalog file
// reader. Bad input must end in startrail::Error (or a JSON parse error), never a crash.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "startrail/catalog/stellarium_reader.h"
#include "startrail/core/error.h"
#include "startrail/simulate/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_discarded()) {
    try {
      (void)startrail::scenario_from_json(j, "fuzz.json");
    } catch (const startrail::Error&) {
    } catch (const nlohmann::json::exception&) {
    }
  }
  try {
    (void)startrail::parse_stellarium(std::vector<unsigned char>(data, data + size), "fuzz.cat");
  } catch (const startrail::Error&) {
  }
  return 0;
}
