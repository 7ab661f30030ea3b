// Reading speed of 1024 x 1024 16-bit frames (FITS, TIFF, PNG) and writing speed of FITS.
#include <benchmark/benchmark.h>
#include <tiffio.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>

#include "startrail/image/fits_direct.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"
#include "startrail/image/render_png.h"
#include "startrail/image/tiff_direct.h"

namespace {
namespace fs = std::filesystem;

const fs::path& bench_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("startrail_image_bench_" + std::to_string(getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

startrail::Image frame() {
  startrail::Image img(1024, 1024);
  for (std::size_t i = 0; i < img.data.size(); ++i) {
    img.data[i] = static_cast<float>((i * 2654435761u) % 4096 * 16);
  }
  return img;
}

fs::path fits_file() {
  static const fs::path p = [] {
    fs::path f = bench_dir() / "frame.fits";
    startrail::write_fits_u16(f, frame());
    return f;
  }();
  return p;
}

fs::path png_file() {
  static const fs::path p = [] {
    fs::path f = bench_dir() / "frame.png";
    startrail::write_png(f, frame(), 16);
    return f;
  }();
  return p;
}

fs::path tiff_file() {
  static const fs::path p = [] {
    fs::path f = bench_dir() / "frame.tiff";
    const startrail::Image img = frame();
    TIFF* t = TIFFOpen(f.c_str(), "w");
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 1024u);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, 1024u);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 16);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 1024u);
    std::vector<std::uint16_t> row(1024);
    for (std::uint32_t y = 0; y < 1024; ++y) {
      for (int x = 0; x < 1024; ++x) row[x] = static_cast<std::uint16_t>(img.at(x, int(y)));
      TIFFWriteScanline(t, row.data(), y, 0);
    }
    TIFFClose(t);
    return f;
  }();
  return p;
}

void BM_ReadFits1024(benchmark::State& state) {
  const fs::path f = fits_file();
  for (auto _ : state) benchmark::DoNotOptimize(startrail::read_image(f));
}
BENCHMARK(BM_ReadFits1024)->Unit(benchmark::kMillisecond);

// The same file through cfitsio (what read_image did before the direct reader).
void BM_ReadFits1024Cfitsio(benchmark::State& state) {
  const fs::path f = fits_file();
  for (auto _ : state) benchmark::DoNotOptimize(startrail::detail::read_fits_cfitsio(f));
}
BENCHMARK(BM_ReadFits1024Cfitsio)->Unit(benchmark::kMillisecond);

void BM_ReadTiff1024(benchmark::State& state) {
  const fs::path f = tiff_file();
  for (auto _ : state) benchmark::DoNotOptimize(startrail::read_image(f));
}
BENCHMARK(BM_ReadTiff1024)->Unit(benchmark::kMillisecond);

// The same file through libtiff (what read_image did before the direct reader), from the
// file's bytes read the same way.
void BM_ReadTiff1024Libtiff(benchmark::State& state) {
  const fs::path f = tiff_file();
  std::vector<std::uint8_t> bytes;
  for (auto _ : state) {
    const std::size_t n = startrail::detail::read_file_bytes(f, bytes);
    benchmark::DoNotOptimize(startrail::detail::read_tiff_libtiff(f, bytes.data(), n));
  }
}
BENCHMARK(BM_ReadTiff1024Libtiff)->Unit(benchmark::kMillisecond);

void BM_ReadPng1024(benchmark::State& state) {
  const fs::path f = png_file();
  for (auto _ : state) benchmark::DoNotOptimize(startrail::read_image(f));
}
BENCHMARK(BM_ReadPng1024)->Unit(benchmark::kMillisecond);

// The same file through libpng + zlib (what read_image did before the direct decoder).
void BM_ReadPng1024Libpng(benchmark::State& state) {
  const fs::path f = png_file();
  for (auto _ : state)
    benchmark::DoNotOptimize(
        startrail::detail::read_png_libpng(f, startrail::detail::read_file_bytes(f)));
}
BENCHMARK(BM_ReadPng1024Libpng)->Unit(benchmark::kMillisecond);

void BM_WriteFits1024(benchmark::State& state) {
  const startrail::Image img = frame();
  const fs::path f = bench_dir() / "out.fits";
  for (auto _ : state) startrail::write_fits_u16(f, img);
}
BENCHMARK(BM_WriteFits1024)->Unit(benchmark::kMillisecond);

}  // namespace

// The overlay path of `startrail extract --overlay`: display stretch of a star frame (sky at
// 100 ADU with noise, a few stars), then the RGB PNG written.
const startrail::Image& star_frame() {
  static const startrail::Image img = [] {
    startrail::Image im(1024, 1024);
    std::uint32_t s = 12345;
    for (float& v : im.data) {
      s = s * 1664525u + 1013904223u;
      v = 100.0f + static_cast<float>((s >> 24) % 21) - 10.0f;
    }
    for (int k = 0; k < 40; ++k)
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx)
          im.at(50 + 23 * k + dx, 40 + 24 * k + dy) +=
              5000.0f / static_cast<float>(1 + dx * dx + dy * dy);
    return im;
  }();
  return img;
}

void BM_RenderGrey1024(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(startrail::render_grey(star_frame()).rgb.data());
}
BENCHMARK(BM_RenderGrey1024)->Unit(benchmark::kMillisecond);

void BM_WritePngRgb1024(benchmark::State& state) {
  const startrail::RgbImage rgb = startrail::render_grey(star_frame());
  const fs::path f = bench_dir() / "overlay.png";
  for (auto _ : state) startrail::write_png_rgb(f, rgb);
  state.counters["bytes"] = static_cast<double>(fs::file_size(f));
}
BENCHMARK(BM_WritePngRgb1024)->Unit(benchmark::kMillisecond);
