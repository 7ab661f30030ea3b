// libFuzzer target: the CSV readers (core/csv.h table, star point rows, the catalog CSV and
// Hipparcos hip_main.dat text readers). Bad input must end in startrail::Error, never in a
// crash, a hang or a sanitizer report.
#include <cstddef>
#include <cstdint>
#include <string>

#include "startrail/catalog/text_readers.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/core/star_point.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const startrail::CsvTable t = startrail::CsvTable::parse(text, "fuzz.csv");
    const startrail::StarPointColumns columns(t);
    for (std::size_t r = 0; r < t.rows(); ++r) (void)columns.read(t, r);
  } catch (const startrail::Error&) {
  }
  try {
    (void)startrail::parse_catalog_csv(text, "fuzz.csv", 2000.0);
  } catch (const startrail::Error&) {
  }
  try {
    (void)startrail::parse_hip_main(text, "fuzz.dat");
  } catch (const startrail::Error&) {
  }
  return 0;
}
