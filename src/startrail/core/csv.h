#pragma once
// CSV tables as spreadsheets and pandas write them (RFC 4180): a header row, then one
// observation per row, comma-separated; a field in double quotes may hold commas, line breaks
// and doubled quotes (""); a UTF-8 byte order mark is skipped; CRLF line ends are accepted.
// Blank lines and lines starting with '#' are skipped (comments). What startrail writes is
// always plain: one header row, no comments, no quotes. Errors name the file, the line and
// the column.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace startrail {

class CsvTable {
 public:
  // Reads and checks that every row has as many fields as the header.
  static CsvTable read(const std::filesystem::path& path);
  static CsvTable parse(const std::string& text, const std::string& source_name);

  const std::vector<std::string>& header() const { return header_; }
  std::size_t rows() const { return rows_.size(); }
  bool has_column(const std::string& name) const;
  // Index of a column; throws Error naming the file if it is missing.
  std::size_t column(const std::string& name) const;

  const std::string& text(std::size_t row, std::size_t col) const { return rows_[row][col]; }
  // Parsed numbers; throw Error "file:line: column 'c': expected a number, got '...'".
  // Non-finite values (nan, inf) are rejected unless allow_nonfinite.
  double number(std::size_t row, std::size_t col, bool allow_nonfinite = false) const;
  long long integer(std::size_t row, std::size_t col) const;
  // 1-based line number in the source of a data row, for messages.
  std::size_t line_of(std::size_t row) const { return lines_[row]; }
  const std::string& source() const { return source_; }

 private:
  std::string source_;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<std::size_t> lines_;
};

// Shortest decimal text that reads back to the same double ("%.17g" trimmed).
std::string format_number(double value);

}  // namespace startrail
