#include "startrail/extract/frame_sequence.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <random>

#include "startrail/extract/synthetic_test_frames.h"
#include "startrail/image/image_io.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;

TEST(FrameSequence, TimesIndicesAndBadFiles) {
  fs::path dir = fs::temp_directory_path() / fmt::format("startrail_frame_sequence_{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::mt19937_64 rng(5);
  std::vector<fs::path> files;
  for (int i = 0; i < 3; ++i) {
    Image img(128, 96, 0.0f);
    synthetic::add_star(img, 40.25 + 10 * i, 50.5, 1.2, 40000);
    synthetic::add_noise(img, rng, 500, 5);
    img.info.time_s = 10.0 + 0.5 * i;
    files.push_back(dir / fmt::format("f{}.fits", i));
    write_fits_u16(files.back(), img);
  }
  files.insert(files.begin() + 1, dir / "junk.fits");
  std::ofstream(files[1]) << "not an image";

  auto out = extract_frame_sequence(files, ExtractOptions{}, {}, 2);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_FALSE(out[1].ok);
  EXPECT_NE(out[1].error.find("junk.fits"), std::string::npos) << out[1].error;
  for (std::size_t i : {0u, 2u, 3u}) {
    ASSERT_TRUE(out[i].ok) << out[i].error;
    ASSERT_EQ(out[i].result.points.size(), 1u);
    const StarPoint& p = out[i].result.points[0];
    EXPECT_EQ(p.frame, static_cast<int>(i));  // frame index = position in the list
    EXPECT_FALSE(out[i].index_time);
    const int k = i == 0 ? 0 : static_cast<int>(i) - 1;  // which star file
    EXPECT_DOUBLE_EQ(p.time_s, 10.0 + 0.5 * k);          // from the TIME_S header
    EXPECT_NEAR(p.x, 40.25 + 10 * k, 0.1);
    EXPECT_NEAR(p.y, 50.5, 0.1);
  }
  // An explicit frame rate wins over the header.
  FrameTimeSources rate;
  rate.rate_hz = 4.0;
  auto timed = extract_frame_sequence(files, ExtractOptions{}, rate, 1);
  EXPECT_DOUBLE_EQ(timed[3].result.points[0].time_s, 0.75);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace startrail
