// Writes the seed corpus: a few tiny valid inputs per fuzz target, made with startrail's own
// writers (FITS, PNG, CSV, JSON) and the libraries' (TIFF, JPEG, via the image tests'
// writers). Usage: make_corpus <corpus folder>. Deterministic: rerunning gives the same files
// (except FITS/PNG writer metadata, which carries none that varies).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "startrail/catalog/stellarium_reader.h"
#include "startrail/core/star_point.h"
#include "startrail/correct/ellipsoid_model.h"
#include "startrail/image/image_io.h"
#include "startrail/image/png_test_util.h"
#include "startrail/image/test_writers.h"
#include "startrail/simulate/scenario.h"
#include "startrail/track/trajectory.h"

namespace fs = std::filesystem;
using namespace startrail;

namespace {

// A 4×4 frame: a 2×2 "star" on a flat background.
Image tiny_image() {
  Image im(4, 4, 100.0f);
  im.at(1, 1) = im.at(2, 1) = im.at(1, 2) = 900.0f;
  im.at(2, 2) = 1200.0f;
  im.info.time_s = 0.25;
  im.info.exposure_s = 0.1;
  return im;
}

void put_u32(std::vector<std::uint8_t>& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_corpus <corpus folder>\n");
    return 2;
  }
  const fs::path root = argv[1];
  auto dir = [&](const char* target) {
    const fs::path d = root / target;
    fs::create_directories(d);
    return d;
  };
  const Image im = tiny_image();
  std::vector<std::uint8_t> grey8(16), grey16(32);
  for (std::size_t i = 0; i < 16; ++i) {
    grey8[i] = static_cast<std::uint8_t>(im.data[i] / 8);
    const auto v = static_cast<std::uint16_t>(im.data[i]);
    grey16[2 * i] = static_cast<std::uint8_t>(v & 0xff);
    grey16[2 * i + 1] = static_cast<std::uint8_t>(v >> 8);
  }
  std::vector<std::uint8_t> rgb8;
  for (auto g : grey8) rgb8.insert(rgb8.end(), {g, static_cast<std::uint8_t>(g / 2), 7});

  write_fits_u16(dir("fits") / "grey16_4x4.fits", im);
  write_png(dir("png") / "grey16_4x4.png", im, 16);
  write_png(dir("png") / "grey8_4x4.png", im, 8, 0.1);
  {  // the direct decoder's other layouts: RGB (Paeth, 3 IDAT chunks) and grey + alpha 16-bit
    testing_util::PngSpec s;
    s.width = s.height = 4;
    s.colour_type = PNG_COLOR_TYPE_RGB;
    s.filters = PNG_FILTER_PAETH;
    s.level = 0;
    s.idat_size = 24;
    const auto rgb = testing_util::encode_png(s, rgb8);
    std::FILE* f = std::fopen((dir("png") / "rgb8_4x4_paeth.png").c_str(), "wb");
    std::fwrite(rgb.data(), 1, rgb.size(), f);
    std::fclose(f);
    s.colour_type = PNG_COLOR_TYPE_GRAY_ALPHA;
    s.bit_depth = 16;
    s.filters = PNG_FILTER_AVG;
    s.idat_size = 8192;
    std::vector<std::uint8_t> ga16;
    for (std::size_t i = 0; i < 16; ++i)
      ga16.insert(ga16.end(), {grey16[2 * i], grey16[2 * i + 1], 0xff, 0x7f});
    const auto ga = testing_util::encode_png(s, ga16);
    f = std::fopen((dir("png") / "ga16_4x4_average.png").c_str(), "wb");
    std::fwrite(ga.data(), 1, ga.size(), f);
    std::fclose(f);
  }

  testing_util::TiffSpec t;
  t.width = t.height = 4;
  testing_util::write_tiff(dir("tiff") / "grey8_4x4.tif", t, grey8);
  t.bps = 16;
  testing_util::write_tiff(dir("tiff") / "grey16_4x4.tif", t, grey16);
  t.bps = 8;
  t.spp = 3;
  t.photometric = PHOTOMETRIC_RGB;
  t.compression = COMPRESSION_LZW;
  testing_util::write_tiff(dir("tiff") / "rgb8_lzw_4x4.tif", t, rgb8);
  // What the direct reader takes: big-endian, two rows per strip, uncompressed RGB.
  t.compression = COMPRESSION_NONE;
  t.big_endian = true;
  t.rows_per_strip = 2;
  testing_util::write_tiff(dir("tiff") / "rgb8_be_strips_4x4.tif", t, rgb8);

  testing_util::write_jpeg(dir("jpeg") / "grey_4x4.jpg", 4, 4, 1, grey8);
  testing_util::write_jpeg(dir("jpeg") / "rgb_4x4.jpg", 4, 4, 3, rgb8);

  const fs::path pnm = dir("pnm");
  testing_util::write_bytes(pnm / "grey_4x4.pgm", std::string("P5\n4 4\n255\n") +
                                                      std::string(grey8.begin(), grey8.end()));
  testing_util::write_bytes(pnm / "grey16_4x4.pgm", "P2\n4 4\n65535\n" +
                                                        std::string("100 100 100 100\n") +
                                                        "100 900 900 100\n100 900 1200 100\n"
                                                        "100 100 100 100\n");
  testing_util::write_bytes(pnm / "rgb_2x2.ppm", "P3\n2 2\n255\n1 2 3 4 5 6 7 8 9 10 11 12\n");

  const fs::path csv = dir("csv");
  std::vector<StarPoint> points(3);
  for (int i = 0; i < 3; ++i) {
    points[static_cast<std::size_t>(i)].frame = i;
    points[static_cast<std::size_t>(i)].time_s = 0.25 * i;
    points[static_cast<std::size_t>(i)].x = 10.5 + i;
    points[static_cast<std::size_t>(i)].y = 20.25 + 0.5 * i;
    points[static_cast<std::size_t>(i)].flux = 1500;
    points[static_cast<std::size_t>(i)].peak = 300;
    points[static_cast<std::size_t>(i)].pixels = 9;
  }
  write_star_points(csv / "points.csv", points);
  write_trajectories(csv / "trajectories.csv", {Trajectory{1, points}});
  testing_util::write_bytes(csv / "quoted_bom.csv",
                            "\xEF\xBB\xBF# comment\nname,\"value, quoted\"\n\"a\"\"b\",1.5\n");

  save_scenario(dir("scenario") / "default.json", ScenarioConfig{});

  std::array<std::array<double, 6>, 6> surfaces{};
  for (std::size_t k = 0; k < 6; ++k) surfaces[k] = {1e-7, 2e-7, -1e-7, 1e-4, -2e-4, 0.5 * k};
  EllipsoidModel::from_surfaces(surfaces, 64, 48).save(dir("ellipsoid_model") / "surfaces.json");

  // Stellarium level 0 (20 zones), one Hipparcos record in zone 3.
  std::vector<std::uint8_t> cat;
  put_u32(cat, kStellariumMagic);
  for (std::uint32_t v : {0u, 0u, 8u, 0u}) put_u32(cat, v);  // type, major, minor, level
  for (std::int32_t v : {-2000, 6000, 256}) put_u32(cat, static_cast<std::uint32_t>(v));
  for (int z = 0; z < 20; ++z) put_u32(cat, z == 3 ? 1u : 0u);
  std::vector<std::uint8_t> rec(28, 0);
  for (std::size_t i = 0; i < 28; ++i) rec[i] = static_cast<std::uint8_t>(3 * i + 1);
  cat.insert(cat.end(), rec.begin(), rec.end());
  testing_util::write_bytes(dir("stellarium") / "level0_one_star.cat", cat);

  const fs::path text = dir("catalog_text");
  testing_util::write_bytes(text / "catalog.csv",
                            "# epoch J2016.5\nhip,ra_deg,dec_deg,vmag,pmra_mas_yr,pmdec_mas_yr,bv\n"
                            "32349,101.287,-16.716,-1.46,-546.0,-1223.1,0.009\n");
  return 0;
}
