#pragma once
// 8-bit RGB pictures for looking at results: a display stretch of an Image, markers
// (circles, crosses, lines) drawn on top, written as PNG. Coordinates follow startrail's
// pixel convention (x right, y down, (0, 0) the centre of the top-left pixel); drawing
// outside the picture is clipped silently.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "startrail/core/uninitialized.h"
#include "startrail/image/image.h"

namespace startrail {

struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, 3 bytes (R, G, B) per pixel

  RgbImage() = default;
  RgbImage(int w, int h, std::uint8_t grey = 0)
      : width(w),
        height(h),
        rgb(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), grey) {}
  std::uint8_t* at(int x, int y) {
    return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x);
  }
  const std::uint8_t* at(int x, int y) const {
    return rgb.data() + 3 * (static_cast<std::size_t>(y) * width + x);
  }
};

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
};
inline constexpr Rgb kRed{255, 0, 0};
inline constexpr Rgb kGreen{0, 255, 0};
inline constexpr Rgb kBlue{0, 96, 255};
inline constexpr Rgb kYellow{255, 255, 0};
inline constexpr Rgb kCyan{0, 255, 255};
inline constexpr Rgb kMagenta{255, 0, 255};
inline constexpr Rgb kWhite{255, 255, 255};

enum class Stretch { kLinear, kAsinh };

struct StretchOptions {
  Stretch stretch = Stretch::kAsinh;
  // Values at or below the low percentile map to black, at or above the high one to white
  // (percentiles of all pixels, 0..100). A star field is sky with a few stars: the median
  // (the sky level) is black, so the noise stays dark grey and cannot wash out the picture,
  // and only star cores (the top 0.005 % of a 1024² frame ≈ 50 px) reach white.
  double low_percentile = 50.0;
  double high_percentile = 99.995;
  // asinh softness: output = asinh(t / a) / asinh(1 / a) for t in [0, 1]; smaller a
  // brightens faint detail more. Ignored for kLinear. 0.25 lifts faint stars a few times
  // above a linear stretch without lifting the noise (at SNR 5 dB, +1σ of noise maps to
  // about 25 % grey).
  double asinh_softness = 0.25;
};

// Grey picture of `image` (R = G = B) using the stretch. A flat image maps to black.
RgbImage render_grey(const Image& image, const StretchOptions& options = {});

// The value at percentile p (0..100) of the image's pixels (nearest rank).
float image_percentile(const Image& image, double percentile);

void draw_pixel(RgbImage& img, int x, int y, Rgb colour);
// Circle outline of `radius` pixels about (cx, cy).
void draw_circle(RgbImage& img, double cx, double cy, double radius, Rgb colour);
// "+" marker with arms of half-length `size` pixels.
void draw_cross(RgbImage& img, double cx, double cy, double size, Rgb colour);
// "x" marker with arms of half-length `size` pixels.
void draw_x(RgbImage& img, double cx, double cy, double size, Rgb colour);
// Straight line from (x0, y0) to (x1, y1).
void draw_line(RgbImage& img, double x0, double y0, double x1, double y1, Rgb colour);

// 8-bit RGB PNG, atomic. Throws Error for an empty or inconsistent image.
void write_png_rgb(const std::filesystem::path& path, const RgbImage& image);

// An 8-bit palette picture: one byte per pixel, the index of its colour in `palette`. The
// fast path for pictures of frames (`extract --overlay`): a grey ramp for the frame and a
// few marker colours fit in 256 entries, and a third of an RGB picture's bytes are drawn,
// stored and compressed.
struct IndexedImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t, DefaultInitAllocator<std::uint8_t>> index;  // row-major
  std::vector<Rgb> palette;  // at most 256 colours; indices beyond it show black

  IndexedImage() = default;
  IndexedImage(int w, int h, std::uint8_t fill = 0)
      : width(w),
        height(h),
        index(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill) {}
  // Pixels left unset: for a renderer that writes every one of them.
  IndexedImage(int w, int h, Uninitialized) : width(w), height(h) {
    index.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  }
  std::uint8_t& at(int x, int y) { return index[static_cast<std::size_t>(y) * width + x]; }
  std::uint8_t at(int x, int y) const { return index[static_cast<std::size_t>(y) * width + x]; }
  // Index of `colour`, appended to the palette if it is not there yet. Throws Error when the
  // palette is full.
  std::uint8_t colour_index(Rgb colour);
};

// Grey levels of render_grey_indexed's ramp: palette entries 0..kGreyRampLevels-1, level k
// the grey round(255 k / (kGreyRampLevels - 1)); the entries above are left for markers.
inline constexpr int kGreyRampLevels = 248;

// Grey picture of `image` for looking at, as palette indices 0..kGreyRampLevels-1 (palette:
// the grey ramp). The same stretch as render_grey (the options' percentiles, asinh or
// linear), made for speed on frames of a million pixels, with two differences from it:
//  - the low percentile (the sky level of a star field) is taken from a subsample of at
//    least 8,192 pixels on a regular grid of rows (exact for smaller images); the high one
//    is exact (nearest rank) when it lies above the subsample's median + 3 robust σ (the
//    star pixels of a star field), else it too comes from the subsample;
//  - the stretch between them is evaluated as 8 cubic pieces (AVX2 + FMA; within 0.2 of a
//    ramp level, else and on other CPUs a table of 8192 steps): a pixel's grey is within one
//    ramp level of the per-pixel definition.
// Non-finite pixels are black (+inf white when the range is not flat).
IndexedImage render_grey_indexed(const Image& image, const StretchOptions& options = {});
// The same into `out`, reusing its storage: a caller drawing frame after frame (e.g. one
// picture per thread) allocates, and faults in, the pixels once.
void render_grey_indexed(const Image& image, IndexedImage& out, const StretchOptions& options = {});

void draw_pixel(IndexedImage& img, int x, int y, std::uint8_t index);
void draw_circle(IndexedImage& img, double cx, double cy, double radius, std::uint8_t index);
void draw_cross(IndexedImage& img, double cx, double cy, double size, std::uint8_t index);
void draw_x(IndexedImage& img, double cx, double cy, double size, std::uint8_t index);
void draw_line(IndexedImage& img, double x0, double y0, double x1, double y1, std::uint8_t index);

// The PNG file of an indexed picture (8-bit palette, the palette padded to 256 entries with
// black), compressed for speed: one deflate block of Huffman-coded literals (no string
// matching, no row filter; code lengths from a histogram of a subsample of rows) — a star
// frame's picture is mostly sky noise, which string matching barely shortens. Throws Error
// for an empty or inconsistent image or a palette of more than 256 colours.
std::vector<std::uint8_t> encode_png_indexed(const IndexedImage& image);
// The same, written atomically to `path`.
void write_png_indexed(const std::filesystem::path& path, const IndexedImage& image);

}  // namespace startrail
