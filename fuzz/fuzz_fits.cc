// libFuzzer target: the FITS reader (takes a path). Differential: the direct reader
// (image/fits_direct.h) and the cfitsio reader must agree on every input — the same image
// bit for bit and FrameInfo, or the same Error — unless the direct reader declines it.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "fuzz/fuzz_input.h"
#include "startrail/core/error.h"
#include "startrail/image/fits_direct.h"
#include "startrail/image/image_io_detail.h"

namespace {
bool same_image(const startrail::Image& a, const startrail::Image& b) {
  const auto& x = a.info;
  const auto& y = b.info;
  auto same_opt = [](const auto& p, const auto& q) {
    return p.has_value() == q.has_value() && (!p || std::memcmp(&*p, &*q, sizeof(*p)) == 0);
  };
  return a.width == b.width && a.height == b.height && a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), 4 * a.data.size()) == 0 &&
         same_opt(x.time_s, y.time_s) && same_opt(x.exposure_s, y.exposure_s) &&
         x.date_obs == y.date_obs && x.attitude.has_value() == y.attitude.has_value() &&
         (!x.attitude || x.attitude->coeffs() == y.attitude->coeffs()) &&
         x.bit_depth == y.bit_depth &&
         std::memcmp(&x.saturation, &y.saturation, sizeof(double)) == 0 && x.keywords == y.keywords;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = startrail::fuzz::write_temp_input("fits", data, size);
  startrail::Image direct;
  bool took = false;
  std::string direct_error, ref_error;
  try {
    took = startrail::detail::read_fits_direct(path, direct);
  } catch (const startrail::Error& e) {
    direct_error = e.what();
  }
  startrail::Image ref;
  try {
    ref = startrail::detail::read_fits_cfitsio(path);
  } catch (const startrail::Error& e) {
    ref_error = e.what();
  }
  if (!direct_error.empty() ? direct_error != ref_error
                            : took && (!ref_error.empty() || !same_image(direct, ref))) {
    std::fprintf(stderr, "direct and cfitsio FITS readers disagree: '%s' vs '%s'\n",
                 direct_error.c_str(), ref_error.c_str());
    std::abort();
  }
  STARTRAIL_FUZZ_EXPECTED_ERRORS(startrail::detail::read_fits(path));
  return 0;
}
