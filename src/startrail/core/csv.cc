#include "startrail/core/csv.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "startrail/core/error.h"

namespace startrail {
namespace {
std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    std::size_t comma = line.find(',', start);
    std::string f =
        line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    // Trim spaces so "1, 2" reads as users expect.
    std::size_t b = f.find_first_not_of(" \t");
    std::size_t e = f.find_last_not_of(" \t");
    fields.push_back(b == std::string::npos ? std::string() : f.substr(b, e - b + 1));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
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
  std::istringstream in(text);
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    if (line.find('\0') != std::string::npos) {
      throw Error(fmt::format("{}:{}: not a text CSV file (binary data)", source_name, line_no));
    }
    auto fields = split_fields(line);
    if (t.header_.empty()) {
      t.header_ = std::move(fields);
      continue;
    }
    if (fields.size() != t.header_.size()) {
      throw Error(fmt::format("{}:{}: expected {} fields as in the header, got {}", source_name,
                              line_no, t.header_.size(), fields.size()));
    }
    t.rows_.push_back(std::move(fields));
    t.lines_.push_back(line_no);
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
