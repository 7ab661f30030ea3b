#pragma once
// Test helper (header only, used by the report tests): a small XML well-formedness check of
// the markup we write — elements balanced and properly nested, attribute values quoted,
// '&' only as an entity, no raw '<' in text. Returns "" when fine, else what is wrong and
// where. Not a general XML parser (no CDATA, comments or DOCTYPE).
#include <cctype>
#include <string>
#include <string_view>
#include <vector>

namespace startrail::report {

inline std::string check_svg(std::string_view s) {
  std::vector<std::string> open;
  auto at = [&](std::size_t i) { return " at byte " + std::to_string(i); };
  auto entity_ok = [&](std::size_t i) {
    const std::size_t semi = s.find(';', i);
    if (semi == std::string_view::npos || semi - i > 10 || semi == i + 1) return false;
    for (std::size_t k = i + 1; k < semi; ++k) {
      if (!std::isalnum(static_cast<unsigned char>(s[k])) && s[k] != '#') return false;
    }
    return true;
  };
  std::size_t i = 0;
  while (i < s.size()) {
    if (s[i] == '&') {
      if (!entity_ok(i)) return "bare '&'" + at(i);
      ++i;
      continue;
    }
    if (s[i] != '<') {
      if (s[i] == '>') return "bare '>'" + at(i);
      ++i;
      continue;
    }
    const bool closing = i + 1 < s.size() && s[i + 1] == '/';
    std::size_t k = i + (closing ? 2 : 1);
    const std::size_t name_start = k;
    while (k < s.size() && (std::isalnum(static_cast<unsigned char>(s[k])) || s[k] == '-' ||
                            s[k] == ':' || s[k] == '_')) {
      ++k;
    }
    if (k == name_start) return "'<' not starting a tag" + at(i);
    const std::string name(s.substr(name_start, k - name_start));
    // Attributes: name="value" pairs until '>' or '/>'.
    bool self_closing = false;
    while (true) {
      while (k < s.size() && std::isspace(static_cast<unsigned char>(s[k]))) ++k;
      if (k >= s.size()) return "unterminated tag <" + name + ">" + at(i);
      if (s[k] == '>') break;
      if (s[k] == '/' && k + 1 < s.size() && s[k + 1] == '>') {
        self_closing = true;
        ++k;
        break;
      }
      if (closing) return "attributes on a closing tag </" + name + ">" + at(i);
      const std::size_t a = k;
      while (k < s.size() && s[k] != '=' && !std::isspace(static_cast<unsigned char>(s[k])) &&
             s[k] != '>') {
        ++k;
      }
      if (k == a || k >= s.size() || s[k] != '=') return "attribute without value" + at(a);
      ++k;
      if (k >= s.size() || (s[k] != '"' && s[k] != '\'')) return "unquoted attribute" + at(k);
      const char q = s[k];
      const std::size_t end = s.find(q, k + 1);
      if (end == std::string_view::npos) return "unterminated attribute" + at(k);
      for (std::size_t v = k + 1; v < end; ++v) {
        if (s[v] == '<') return "'<' in an attribute" + at(v);
        if (s[v] == '&' && !entity_ok(v)) return "bare '&' in an attribute" + at(v);
      }
      k = end + 1;
    }
    if (closing) {
      if (open.empty() || open.back() != name) {
        return "</" + name + "> closes " + (open.empty() ? "nothing" : "<" + open.back() + ">") +
               at(i);
      }
      open.pop_back();
    } else if (!self_closing) {
      open.push_back(name);
    }
    i = k + 1;
  }
  if (!open.empty()) return "<" + open.back() + "> not closed";
  return "";
}

}  // namespace startrail::report
