#include "startrail/correct/corrected_point.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "startrail/core/error.h"

namespace startrail {
namespace {

std::filesystem::path scratch(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("startrail-corrected-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir / name;
}

TEST(CorrectedPoint, StatusNamesRoundTrip) {
  for (auto s : {CorrectionStatus::kCorrected, CorrectionStatus::kNoCandidate,
                 CorrectionStatus::kNotFitted, CorrectionStatus::kModelMisfit})
    EXPECT_EQ(parse_correction_status(to_string(s)), s);
  EXPECT_FALSE(parse_correction_status("fixed").has_value());
}

TEST(CorrectedPoint, FileRoundTrip) {
  std::vector<CorrectedPoint> in(2);
  in[0].trajectory = 3;
  in[0].point.frame = 7;
  in[0].point.time_s = 7.5;
  in[0].point.x = 100.25;
  in[0].point.y = 200.5;
  in[0].point.hip = 91262;
  in[0].x_corr = 100.125;
  in[0].y_corr = 200.375;
  in[0].sigma_corr = 0.05;
  in[0].status = CorrectionStatus::kCorrected;
  in[1] = in[0];
  in[1].point.frame = 8;
  in[1].point.time_s = 8.5;
  in[1].status = CorrectionStatus::kNoCandidate;
  const auto path = scratch("round_trip.csv");
  write_corrected_points(path, in);
  const auto out = read_corrected_points(path);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].trajectory, 3);
  EXPECT_EQ(out[0].point.frame, 7);
  EXPECT_DOUBLE_EQ(out[0].point.x, 100.25);
  EXPECT_DOUBLE_EQ(out[0].x_corr, 100.125);
  EXPECT_DOUBLE_EQ(out[0].y_corr, 200.375);
  EXPECT_DOUBLE_EQ(out[0].sigma_corr, 0.05);
  EXPECT_EQ(out[0].point.hip, 91262);
  EXPECT_EQ(out[0].status, CorrectionStatus::kCorrected);
  EXPECT_EQ(out[1].status, CorrectionStatus::kNoCandidate);
}

TEST(CorrectedPoint, RefusesUnknownStatusNamingTheLine) {
  const auto path = scratch("bad_status.csv");
  std::ofstream(path) << "trajectory,frame,time_s,x,y,x_corr,y_corr,status\n"
                         "1,0,0,1,2,1,2,corrected\n"
                         "1,1,1,1,2,1,2,fixed\n";
  try {
    read_corrected_points(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(":3:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fixed"), std::string::npos) << e.what();
  }
}

TEST(CorrectedPoint, RefusesMissingColumn) {
  const auto path = scratch("missing.csv");
  std::ofstream(path) << "trajectory,frame,time_s,x,y,x_corr,status\n1,0,0,1,2,1,corrected\n";
  EXPECT_THROW(read_corrected_points(path), Error);
}

}  // namespace
}  // namespace startrail
