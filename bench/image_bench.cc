// Reading speed of 1024 x 1024 16-bit frames (FITS, TIFF, PNG) and writing speed of FITS.
#include <benchmark/benchmark.h>
#include <tiffio.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <vector>

#include "startrail/image/fits_direct.h"
#include "startrail/image/image_io.h"
#include "startrail/image/image_io_detail.h"
#include "startrail/image/png_direct.h"
#include "startrail/image/png_test_util.h"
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

// Decoding speed by PNG row filter: a 1024² noisy sky (8-bit RGB, background 20, σ ≈ 3 DN;
// or 16-bit grey, 1000 + σ ≈ 30) encoded with libpng under one filter for every row
// (0 none, 1 sub, 2 up, 3 average, 4 Paeth; libpng's writer picks among them per row by
// default, and many writers choose Paeth for noisy images). Direct decoder vs libpng, from
// bytes already in memory.
std::vector<std::uint8_t> filtered_png(int filter, bool rgb8) {
  namespace tu = startrail::testing_util;
  constexpr int kFilterMasks[] = {PNG_FILTER_NONE, PNG_FILTER_SUB, PNG_FILTER_UP, PNG_FILTER_AVG,
                                  PNG_FILTER_PAETH};
  tu::PngSpec spec;
  spec.width = spec.height = 1024;
  spec.bit_depth = rgb8 ? 8 : 16;
  spec.colour_type = rgb8 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY;
  spec.filters = kFilterMasks[filter];
  const std::size_t n = std::size_t{1024} * 1024 * (rgb8 ? 3 : 1);
  std::vector<std::uint8_t> samples(rgb8 ? n : 2 * n);
  std::uint32_t state = 12345;
  auto noise = [&] {  // sum of 4 uniform bytes: mean 510, σ ≈ 148
    int sum = 0;
    for (int k = 0; k < 4; ++k) {
      state = state * 1664525u + 1013904223u;
      sum += static_cast<int>(state >> 24);
    }
    return (sum - 510) / 148.0;
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (rgb8) {
      samples[i] = static_cast<std::uint8_t>(std::clamp(20.0 + 3.0 * noise(), 0.0, 255.0));
    } else {
      const auto v = static_cast<std::uint16_t>(std::clamp(1000.0 + 30.0 * noise(), 0.0, 65535.0));
      std::memcpy(&samples[2 * i], &v, 2);
    }
  }
  return tu::encode_png(spec, samples);
}

void BM_DecodePngByFilter(benchmark::State& state) {
  const std::vector<std::uint8_t> bytes =
      filtered_png(static_cast<int>(state.range(0)), state.range(1) == 0);
  const bool direct = state.range(2) == 0;
  startrail::Image img;
  for (auto _ : state) {
    if (direct) {
      if (!startrail::detail::read_png_direct(bytes, img)) {
        state.SkipWithError("the direct decoder declined the file");
        return;
      }
    } else {
      img = startrail::detail::read_png_libpng("bench.png", bytes);
    }
    benchmark::DoNotOptimize(img.data.data());
  }
  state.counters["kB"] = static_cast<double>(bytes.size()) / 1000.0;
}
// Args: filter (0–4), layout (0 8-bit RGB, 1 16-bit grey), decoder (0 direct, 1 libpng).
BENCHMARK(BM_DecodePngByFilter)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1}, {0, 1}})
    ->Unit(benchmark::kMillisecond);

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
