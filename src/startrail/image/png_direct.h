#pragma once
// A direct decoder for the common PNG (8- or 16-bit grey, grey + alpha, RGB or RGBA, not
// interlaced), inflating with libdeflate instead of zlib through libpng: a 1024² RGB frame
// in 7.0 ms instead of 14.2–16.2 ms (bench_lost: BM_LostDecodePng vs BM_LostDecodeLibpng,
// same run, idle machine); a noisy Paeth-filtered one in half libpng's time
// (bench_image: BM_DecodePngByFilter).
#include <cstdint>
#include <vector>

#include "startrail/image/image.h"

namespace startrail::detail {

// True: `image` holds exactly what read_png_libpng returns for `bytes` (pixels bit for bit,
// bit depth and saturation; proven by png_direct_test.cc and fuzz/fuzz_png.cc). False: the
// file is not one this decoder handles with certainty (a palette, fewer than 8 bits,
// interlacing, a CRC or zlib error, an unknown critical chunk, a truncated file...) and
// `image` is untouched; decode it through libpng then, so errors for bad files stay
// libpng's. Never throws.
bool read_png_direct(const std::vector<std::uint8_t>& bytes, Image& image);

// One row of decoded samples to grey floats: `channels` samples of `bit_depth` (8 or 16)
// bits per pixel, 16-bit ones in native byte order (or big-endian, as stored in the file,
// if `big_endian`); grey is the first sample, colour (`colour`) the BT.601 luma of the first
// three; any further sample (alpha) is ignored. Shared by both decoders so that their
// pixels are the same floats.
void convert_png_row(const std::uint8_t* row, int channels, bool colour, int bit_depth,
                     bool big_endian, std::uint32_t width, float* dst);

}  // namespace startrail::detail
