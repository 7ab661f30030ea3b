#include "startrail/core/csv.h"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string_view>

#include "startrail/core/error.h"

namespace startrail {
namespace {

std::string trim_blanks(const std::string& f) {
  const std::size_t b = f.find_first_not_of(" \t");
  const std::size_t e = f.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : f.substr(b, e - b + 1);
}

// Splits one record starting at text[pos] (RFC 4180: a field in double quotes may hold
// commas, line breaks and doubled quotes ""). Moves pos past the record's line break and
// counts the lines it spans. Unquoted fields are trimmed of spaces so "1, 2" reads as users
// expect; quoted fields are kept as written.
std::vector<std::string> split_record(const std::string& text, std::size_t& pos, std::size_t& lines,
                                      const std::string& source, std::size_t first_line) {
  std::vector<std::string> fields;
  std::string field;
  bool quoted = false;       // this field was quoted
  bool in_quotes = false;    // inside the quotes now
  bool after_quote = false;  // the closing quote was seen: only blanks may follow
  lines = 1;
  while (pos < text.size()) {
    const char c = text[pos++];
    if (in_quotes) {
      if (c == '"') {
        if (pos < text.size() && text[pos] == '"') {
          field += '"';
          ++pos;
        } else {
          in_quotes = false;
          after_quote = true;
        }
      } else {
        if (c == '\n') ++lines;
        field += c;
      }
      continue;
    }
    if (c == ',') {
      fields.push_back(quoted ? field : trim_blanks(field));
      field.clear();
      quoted = after_quote = false;
      continue;
    }
    if (c == '\n') break;
    if (c == '\r' && (pos >= text.size() || text[pos] == '\n')) continue;
    if (c == '"' && !quoted && trim_blanks(field).empty()) {
      field.clear();
      quoted = in_quotes = true;
      continue;
    }
    if (after_quote) {
      if (c == ' ' || c == '\t') continue;
      throw Error(
          fmt::format("{}:{}: text after a closing quote (a quote inside a quoted field "
                      "is written as \"\")",
                      source, first_line + lines - 1));
    }
    if (c == '"')
      throw Error(
          fmt::format("{}:{}: a quote inside an unquoted field; quote the whole field "
                      "and double the quote (\"\")",
                      source, first_line + lines - 1));
    field += c;
  }
  if (in_quotes)
    throw Error(fmt::format("{}:{}: a quoted field is not closed", source, first_line));
  fields.push_back(quoted ? field : trim_blanks(field));
  return fields;
}

}  // namespace

CsvTable CsvTable::read(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw Error(fmt::format("'{}' is a folder, not a CSV file", path.string()));
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw Error(fmt::format(
        "cannot open '{}': {}", path.string(),
        std::filesystem::exists(path, ec) ? "permission denied or unreadable" : "no such file"));
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path.string());
}

CsvTable CsvTable::parse(const std::string& text, const std::string& source_name) {
  CsvTable t;
  t.source_ = source_name;
  if (text.find('\0') != std::string::npos) {
    const std::size_t at = text.find('\0');
    const auto line = 1 + std::count(text.begin(), text.begin() + static_cast<long>(at), '\n');
    throw Error(fmt::format("{}:{}: not a text CSV file (binary data)", source_name, line));
  }
  // A UTF-8 byte order mark (what spreadsheets write) is not part of the first name.
  std::size_t pos = text.rfind("\xEF\xBB\xBF", 0) == 0 ? 3 : 0;
  std::size_t line_no = 1;
  while (pos < text.size()) {
    const std::size_t line_end = text.find('\n', pos);
    const std::string_view line(text.data() + pos,
                                (line_end == std::string::npos ? text.size() : line_end) - pos);
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string_view::npos || line[0] == '#') {  // blank or comment line
      pos = line_end == std::string::npos ? text.size() : line_end + 1;
      ++line_no;
      continue;
    }
    std::size_t spanned = 1;
    auto fields = split_record(text, pos, spanned, source_name, line_no);
    const std::size_t record_line = line_no;
    line_no += spanned;
    if (t.header_.empty()) {
      t.header_ = std::move(fields);
      continue;
    }
    if (fields.size() != t.header_.size()) {
      throw Error(fmt::format("{}:{}: expected {} fields as in the header, got {}", source_name,
                              record_line, t.header_.size(), fields.size()));
    }
    t.rows_.push_back(std::move(fields));
    t.lines_.push_back(record_line);
  }
  if (t.header_.empty())
    throw Error(fmt::format("{}: empty CSV file (no header row)", source_name));
  return t;
}

bool CsvTable::has_column(const std::string& name) const {
  for (const auto& h : header_)
    if (h == name) return true;
  return false;
}

std::size_t CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == name) return i;
  throw Error(fmt::format("{}: missing column '{}'", source_, name));
}

double CsvTable::number(std::size_t row, std::size_t col, bool allow_nonfinite) const {
  const std::string& s = rows_[row][col];
  double v = 0;
  const char* first = s.data();
  const char* last = s.data() + s.size();
  if (!s.empty() && s[0] == '+') ++first;
  auto [ptr, ec] = std::from_chars(first, last, v);
  if (s.empty() || ec != std::errc() || ptr != last) {
    throw Error(fmt::format("{}:{}: column '{}': expected a number, got '{}'", source_, lines_[row],
                            header_[col], s));
  }
  if (!allow_nonfinite && !std::isfinite(v)) {
    throw Error(fmt::format("{}:{}: column '{}': value '{}' is not finite", source_, lines_[row],
                            header_[col], s));
  }
  return v;
}

long long CsvTable::integer(std::size_t row, std::size_t col) const {
  const std::string& s = rows_[row][col];
  long long v = 0;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || ptr != s.data() + s.size()) {
    throw Error(fmt::format("{}:{}: column '{}': expected an integer, got '{}'", source_,
                            lines_[row], header_[col], s));
  }
  return v;
}

std::string format_number(double value) {
  char buf[64];
  auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  if (ec != std::errc()) return fmt::format("{}", value);
  return std::string(buf, ptr);
}

}  // namespace startrail
