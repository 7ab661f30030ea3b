// libFuzzer target: the PNG reader, from bytes in memory (the path only names the input).
// Differential: the direct decoder (image/png_direct.h) and libpng must agree on every input
// the direct decoder takes — the same pixels bit for bit, bit depth and saturation. Each
// input is tried as it is and with its chunk CRCs made right, so that mutations reach the
// checks behind the CRCs (IHDR fields, the zlib stream, the filter bytes).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz/fuzz_input.h"
#include "startrail/core/error.h"
#include "startrail/image/image_io_detail.h"
#include "startrail/image/png_direct.h"
#include "startrail/image/png_test_util.h"

namespace {

void check_agree(const std::vector<std::uint8_t>& bytes) {
  startrail::Image direct;
  if (!startrail::detail::read_png_direct(bytes, direct)) return;
  std::string ref_error;
  startrail::Image ref;
  try {
    ref = startrail::detail::read_png_libpng("fuzz-input", bytes);
  } catch (const startrail::Error& e) {
    ref_error = e.what();
  }
  if (!ref_error.empty() || !startrail::fuzz::same_pixels(direct, ref)) {
    std::fprintf(stderr, "direct and libpng PNG decoders disagree: libpng says '%s'\n",
                 ref_error.c_str());
    std::abort();
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> bytes(data, data + size);
  check_agree(bytes);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::detail::read_png("fuzz-input", bytes));
  startrail::testing_util::refresh_png_crcs(bytes);
  check_agree(bytes);
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::detail::read_png("fuzz-input", bytes));
  return 0;
}
