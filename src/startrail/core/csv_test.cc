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

TEST(Csv, ReadsWhatSpreadsheetsWrite) {
  // UTF-8 byte order mark, CRLF, quoted names and values (RFC 4180).
  CsvTable t = CsvTable::parse(
      "\xEF\xBB\xBF\"frame\",\"x\",\"note\"\r\n0,\"1.5\",\"a, b\"\r\n1,2,\"say \"\"hi\"\"\"\r\n"
      "2,3,\"two\nlines\"\r\n3,4,  \"  kept  \"  \r\n",
      "sheet.csv");
  ASSERT_EQ(t.header().size(), 3u);
  EXPECT_EQ(t.header()[0], "frame");  // not "\xEF\xBB\xBFframe"
  ASSERT_EQ(t.rows(), 4u);
  EXPECT_DOUBLE_EQ(t.number(0, t.column("x")), 1.5);
  EXPECT_EQ(t.text(0, 2), "a, b");
  EXPECT_EQ(t.text(1, 2), "say \"hi\"");
  EXPECT_EQ(t.text(2, 2), "two\nlines");
  EXPECT_EQ(t.text(3, 2), "  kept  ");
  EXPECT_EQ(t.line_of(2), 4u);
  EXPECT_EQ(t.line_of(3), 6u);  // the record before spans two lines
  EXPECT_EQ(CsvTable::parse("a,b\n\"\",2\n", "e").text(0, 0), "");
  // Malformed quoting names the line.
  auto error_of = [](const std::string& text) {
    try {
      CsvTable::parse(text, "q.csv");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(error_of("a,b\n1,\"open\n2,3\n").find("q.csv:2: a quoted field is not closed"),
            std::string::npos);
  EXPECT_NE(error_of("a,b\n1,\"x\"y\n").find("q.csv:2"), std::string::npos);
  EXPECT_NE(error_of("a,b\n1,x\"y\n").find("q.csv:2"), std::string::npos);
  EXPECT_NE(error_of("a,b\n1,\"x,y\"\n2\n").find("q.csv:3: expected 2 fields"), std::string::npos);
}

TEST(Csv, FormatNumberRoundTrips) {
  for (double v : {0.1, 1.0 / 3.0, -1e-300, 123456789.123456789}) {
    EXPECT_EQ(std::stod(format_number(v)), v);
  }
}

}  // namespace
}  // namespace startrail
