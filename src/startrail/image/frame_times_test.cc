#include "startrail/image/frame_times.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>

#include "startrail/core/error.h"
#include "startrail/image/image_io.h"
#include "startrail/image/test_util.h"

namespace startrail {
namespace {
namespace fs = std::filesystem;
using testing_util::scratch_dir;

void write_text(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }

TEST(FrameTimes, ReadsCsvAndLooksUpByPathOrName) {
  const fs::path dir = scratch_dir();
  write_text(dir / "frames.csv",
             "# frame times, seconds from start\nfile,exposure_s,time_s\n"
             "frame_0000.fits,0.1,0\nframe_0001.fits,0.1,0.05\nsub/frame_0002.fits,0.1,0.1\n");
  const auto t = read_frame_times(dir / "frames.csv");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t.at("frame_0001.fits"), 0.05);
  EXPECT_EQ(lookup_frame_time(t, dir / "frame_0001.fits"), 0.05);  // by file name
  EXPECT_EQ(lookup_frame_time(t, "sub/frame_0002.fits"), 0.1);     // as listed
  EXPECT_EQ(lookup_frame_time(t, "sub/./frame_0002.fits"), 0.1);   // normalised
  EXPECT_EQ(lookup_frame_time(t, "frame_0009.fits"), std::nullopt);
}

TEST(FrameTimes, CsvErrorsNameFileAndLine) {
  const fs::path dir = scratch_dir();
  const std::pair<const char*, const char*> cases[] = {
      {"nocol.csv", "file,t\na.fits,1\n"},
      {"dup.csv", "file,time_s\na.fits,1\na.fits,2\n"},
      {"nan.csv", "file,time_s\na.fits,nan\n"},
      {"text.csv", "file,time_s\na.fits,soon\n"},
  };
  for (const auto& [name, text] : cases) {
    write_text(dir / name, text);
    try {
      read_frame_times(dir / name);
      ADD_FAILURE() << name;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(read_frame_times(dir / "missing.csv"), Error);
}

TEST(FrameTimes, FromRate) {
  EXPECT_EQ(frame_time_from_rate(0, 20.0), 0.0);
  EXPECT_DOUBLE_EQ(frame_time_from_rate(7, 20.0), 0.35);
  EXPECT_DOUBLE_EQ(frame_time_from_rate(3, 4.0, 10.0), 10.75);
  EXPECT_THROW(frame_time_from_rate(1, 0.0), Error);
  EXPECT_THROW(frame_time_from_rate(1, -5.0), Error);
  EXPECT_THROW(frame_time_from_rate(1, std::numeric_limits<double>::infinity()), Error);
}

TEST(FrameTimes, ResolveOrderCsvThenRateThenHeader) {
  FrameInfo header;
  header.time_s = 9.0;
  FrameTimeSources none;
  EXPECT_EQ(resolve_frame_time(none, "a.fits", 3, header), 9.0);
  EXPECT_THROW(resolve_frame_time(none, "a.fits", 3, FrameInfo{}), Error);
  FrameTimeSources rate;
  rate.rate_hz = 10.0;
  EXPECT_DOUBLE_EQ(resolve_frame_time(rate, "a.fits", 3, header), 0.3);
  FrameTimeSources csv;
  csv.csv_times = std::map<std::string, double>{{"a.fits", 1.25}};
  csv.rate_hz = 10.0;
  EXPECT_EQ(resolve_frame_time(csv, "dir/a.fits", 3, header), 1.25);
  EXPECT_THROW(resolve_frame_time(csv, "b.fits", 3, header), Error);
}

TEST(FrameTimes, HeaderTimeComesFromFits) {
  const fs::path dir = scratch_dir();
  Image img(4, 4, 10.0f);
  img.info.time_s = 12.345678901234567;
  write_fits_u16(dir / "f.fits", img);
  const Image back = read_image(dir / "f.fits");
  EXPECT_EQ(resolve_frame_time({}, dir / "f.fits", 0, back.info), 12.345678901234567);
}

}  // namespace
}  // namespace startrail
