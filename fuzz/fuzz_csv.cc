// libFuzzer target: the CSV parser and the two CSV files built on it (star points and
// trajectories, which take a path).
#include <string>

#include "fuzz/fuzz_input.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/core/star_point.h"
#include "startrail/track/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::CsvTable::parse(text, "fuzz-input"));
  const auto path = startrail::fuzz::write_temp_input("csv", data, size);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::read_star_points(path));
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::read_trajectories(path));
  return 0;
}
