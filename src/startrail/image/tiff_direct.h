#pragma once
// A direct reader for the plain TIFF file (classic TIFF, uncompressed strips, grey or RGB,
// 8/16/32-bit integer or 32/64-bit float samples: what cameras' SDKs and `pnmtotiff` write,
// and both real frames of ../shared/data/real), without libtiff: loading libtiff maps and
// relocates six more shared libraries (libwebp, libzstd, liblzma, libLerc, libjbig,
// libdeflate), ≈ 2.5 ms of a one-frame process.
#include <cstddef>
#include <cstdint>
#include <filesystem>

#include "startrail/image/image.h"

namespace startrail::detail {

// True: `image` holds exactly what read_tiff_libtiff on the same bytes returns (pixels bit
// for bit, bit depth and saturation; proven by tiff_direct_test.cc and, differentially, by
// fuzz/fuzz_tiff.cc). False: the file is not one this reader handles with certainty
// (compression, tiles, separate planes, an orientation, BigTIFF, a short or out-of-file strip,
// a tag out of order...) and `image` is untouched: read it through libtiff then, so errors
// for bad files stay libtiff's. Throws Error only where the libtiff path throws the same
// Error (an image too large, NaN or infinite float pixels).
bool read_tiff_direct(const std::filesystem::path& path, const std::uint8_t* bytes,
                      std::size_t size, Image& image);

// The reader through libtiff (any TIFF libtiff reads; its first directory), from the file's
// bytes in memory.
Image read_tiff_libtiff(const std::filesystem::path& path, const std::uint8_t* bytes,
                        std::size_t size);

}  // namespace startrail::detail
