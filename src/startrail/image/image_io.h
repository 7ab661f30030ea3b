#pragma once
// Reading and writing images. The format is recognised from the file's first bytes (not its
// name): FITS, PNG, TIFF, JPEG, PGM/PNM. Colour images are converted to grey
// (ITU-R BT.601 luma). Readers throw Error naming the file and the problem on a missing,
// truncated, corrupt or unsupported file; they never crash on bad bytes.
//
// Orientation (all formats): startrail's pixel (x, y) has x right, y down, (0, 0) the centre
// of the top-left pixel. PNG, TIFF, JPEG and PNM store the top row first, so their row r is
// our y = r. FITS stores the BOTTOM row first (FITS pixel [i, j] is 1-based, j up, and viewers
// such as DS9 and astropy/matplotlib with origin='lower' draw row 1 at the bottom), so:
//     our (x, y)  <->  FITS pixel (i, j) = (x + 1, H - y)      [1-based i, j]
// i.e. our y = H-1 (bottom row) is FITS row 1. Files written by write_fits_u16 therefore look
// upright in DS9 / astropy and read back exactly. A TIFF Orientation tag other than
// top-left (1) is applied, so the image is returned as it is meant to be seen (orientations
// 5..8 swap width and height). JPEG EXIF orientation is not applied.
//
// Supported input:
//   FITS  first HDU holding a 2-D image (NAXIS 2, or more axes of length 1; tile-compressed
//         images included); BITPIX 8/16/32/64/-32/-64; BZERO/BSCALE applied by cfitsio.
//         Header: TIME_S (s from data set start, startrail card), DATE-OBS, EXPTIME (s),
//         Q0..Q3 (truth attitude, all four or none), SATURATE, BITDEPTH (startrail card;
//         otherwise |BITPIX|); all other cards except structural ones (SIMPLE, BITPIX,
//         NAXISn, EXTEND, BZERO, BSCALE, XTENSION, PCOUNT, GCOUNT, COMMENT, HISTORY, ...)
//         go into info.keywords, string values without their quotes.
//   PNG   1/2/4/8/16-bit grey, grey+alpha, RGB, RGBA, palette; alpha dropped; low bit depths
//         expanded to 8 bits.
//   TIFF  8/16/32-bit unsigned or signed integer or 32/64-bit float samples, grey (min-is-black or
//         min-is-white) or RGB, with or without extra (alpha) samples, contiguous or planar,
//         strips or tiles, any compression libtiff decodes. First directory only.
//   JPEG  8-bit grey or colour (YCbCr/RGB: libjpeg's luma channel = BT.601). Warnings from
//         libjpeg (e.g. premature end of data) are treated as errors.
//   PNM   P2/P5 (grey), P3/P6 (colour), maxval 1..65535.
// bit_depth / saturation: 8-bit data -> 8 / 255, 16-bit -> 16 / 65535, PNM maxval M ->
// bits to hold M / M; FITS: SATURATE card if present, else the largest value of the integer
// type after BZERO/BSCALE (float data: FLT_MAX, i.e. nothing saturates).
// Limits: width and height must be 1..65536 and width*height <= 2^28; checked before any
// pixel memory is allocated.
// Non-finite pixels (NaN/inf in float FITS or TIFF, and BLANK pixels of integer FITS) are
// refused with an Error naming the file, the number of such pixels and the first one's (x, y): downstream stages assume
// finite data. Replace blanks before handing such files to startrail.
#include <cstddef>
#include <filesystem>

#include "startrail/image/image.h"

namespace startrail {

enum class ImageFormat { kFits, kPng, kTiff, kJpeg, kPnm, kUnknown };

// Name of a format ("FITS", "PNG", ...), for messages.
const char* image_format_name(ImageFormat format);

// Throws Error if the file cannot be opened; kUnknown for an empty or unrecognised file.
ImageFormat detect_image_format(const std::filesystem::path& path);
Image read_image(const std::filesystem::path& path);

// Largest accepted image side and pixel count (see above).
inline constexpr int kMaxImageSide = 65536;
inline constexpr std::size_t kMaxImagePixels = std::size_t{1} << 28;

// 16-bit unsigned FITS (BITPIX 16, BZERO 32768), values rounded and clamped to [0, 65535];
// header cards from info (DATE-OBS, EXPTIME, TIME_S, Q0..Q3, ...). Written atomically.
// Also writes SATURATE (info.saturation) and BITDEPTH (info.bit_depth); info.keywords are
// written after them (numbers and T/F as such, everything else as strings), except those
// that would clash with the structural or startrail cards above, which are skipped.
// Doubles are written with 17 significant digits, so they read back exactly.
// Throws Error for an empty image or a non-finite pixel.
void write_fits_u16(const std::filesystem::path& path, const Image& image);
// 16-bit (or 8-bit) grey PNG, values clamped; `scale` multiplies values first. Atomic.
// Values are rounded to the nearest integer; NaN pixels throw Error.
void write_png(const std::filesystem::path& path, const Image& image, int bit_depth = 16,
               double scale = 1.0);

}  // namespace startrail
