#pragma once
// A direct reader for the plain FITS file (a primary-HDU 2-D image, BITPIX 8/16/32/-32/-64,
// what write_fits_u16 and `startrail simulate` write), without cfitsio: loading cfitsio
// costs ~40 ms of process start-up (it pulls in libcurl, GnuTLS, Kerberos...).
#include <filesystem>

#include "startrail/image/image.h"

namespace startrail::detail {

// True: `image` holds exactly what read_fits_cfitsio(path) returns (pixels bit for bit,
// FrameInfo field by field; proven by fits_direct_test.cc and fuzz/fuzz_fits.cc). False:
// the file is not one this reader handles with certainty (an extension, compression, an
// unusual card, a truncated file...) and `image` is untouched; read through cfitsio then,
// so errors for bad files stay cfitsio's. Throws Error only where the cfitsio path throws
// the same Error (a bad TIME_S/Q0..Q3/... value, NaN pixels).
bool read_fits_direct(const std::filesystem::path& path, Image& image);

// The reader through cfitsio (any FITS file cfitsio reads; the first HDU holding an image).
Image read_fits_cfitsio(const std::filesystem::path& path);

}  // namespace startrail::detail
