#pragma once
// Internals shared by the format readers in image/ (not a public interface).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/image/image.h"

namespace startrail::detail {

// Throws Error naming the file unless 1 <= w, h <= kMaxImageSide and w*h <= kMaxImagePixels.
void check_image_size(const std::filesystem::path& path, long long width, long long height);
// The whole file; throws Error if it cannot be read.
std::vector<std::uint8_t> read_file_bytes(const std::filesystem::path& path);
// The same into buf[0..n), n returned; buf only grows (its size may exceed n), so a buffer
// reused across frames is neither reallocated nor zero-filled again.
std::size_t read_file_bytes(const std::filesystem::path& path, std::vector<std::uint8_t>& buf);
// Throws Error naming the file if any pixel is NaN or infinite.
void check_finite(const std::filesystem::path& path, const Image& image);

// BT.601 luma of an RGB triple.
inline float luma601(float r, float g, float b) { return 0.299f * r + 0.587f * g + 0.114f * b; }

Image read_fits(const std::filesystem::path& path);
// The direct decoder (png_direct.h) where it takes the file, libpng otherwise.
Image read_png(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);
// Through libpng only (any PNG libpng reads).
Image read_png_libpng(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);
Image read_tiff(const std::filesystem::path& path);
Image read_jpeg(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);
Image read_pnm(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);

}  // namespace startrail::detail
