#pragma once
// Reading and writing images. The format is recognised from the file's first bytes (not its
// name): FITS, PNG, TIFF, JPEG, PGM/PNM. Colour images are converted to grey
// (ITU-R BT.601 luma). Readers throw Error naming the file and the problem on a missing,
// truncated, corrupt or unsupported file; they never crash on bad bytes.
#include <filesystem>

#include "startrail/image/image.h"

namespace startrail {

enum class ImageFormat { kFits, kPng, kTiff, kJpeg, kPnm, kUnknown };

ImageFormat detect_image_format(const std::filesystem::path& path);
Image read_image(const std::filesystem::path& path);

// 16-bit unsigned FITS (BITPIX 16, BZERO 32768), values rounded and clamped to [0, 65535];
// header cards from info (DATE-OBS, EXPTIME, TIME_S, Q0..Q3, ...). Written atomically.
void write_fits_u16(const std::filesystem::path& path, const Image& image);
// 16-bit (or 8-bit) grey PNG, values clamped; `scale` multiplies values first. Atomic.
void write_png(const std::filesystem::path& path, const Image& image, int bit_depth = 16,
               double scale = 1.0);

}  // namespace startrail
