#include "startrail/core/csv.h"

#include <gtest/gtest.h>

#include <cmath>

#include "startrail/core/error.h"

namespace startrail {
namespace {

TEST(Csv, ParsesHeaderRowsAndComments) {
  CsvTable t = CsvTable::parse("# epoch J2000\nframe,x, y\n0,1.5,2\r\n\n1,-3e2,+4\n", "mem");
  ASSERT_EQ(t.rows(), 2u);
  EXPECT_EQ(t.column("y"), 2u);
  EXPECT_DOUBLE_EQ(t.number(1, t.column("x")), -300.0);
  EXPECT_DOUBLE_EQ(t.number(1, t.column("y")), 4.0);
  EXPECT_EQ(t.integer(1, 0), 1);
  EXPECT_EQ(t.line_of(1), 5u);
}

TEST(Csv, ErrorsNameFileLineAndColumn) {
  CsvTable t = CsvTable::parse("a,b\n1,xyz\n2,nan\n", "pts.csv");
  try {
    t.number(0, 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pts.csv:2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'b'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(t.number(1, 1), Error);
  EXPECT_TRUE(std::isnan(t.number(1, 1, true)));
  EXPECT_THROW(t.column("c"), Error);
  EXPECT_THROW(CsvTable::parse("a,b\n1\n", "x"), Error);
  EXPECT_THROW(CsvTable::parse("", "x"), Error);
  EXPECT_THROW(CsvTable::parse(std::string("a\n\0\n", 4), "x"), Error);
  EXPECT_THROW(CsvTable::read("/nonexistent/file.csv"), Error);
}

TEST(Csv, FormatNumberRoundTrips) {
  for (double v : {0.1, 1.0 / 3.0, -1e-300, 123456789.123456789}) {
    EXPECT_EQ(std::stod(format_number(v)), v);
  }
}

}  // namespace
}  // namespace startrail
