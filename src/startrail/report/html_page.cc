#include "startrail/report/html_page.h"

#include <fmt/format.h>

#include "startrail/report/svg_plot.h"

namespace startrail::report {

std::string html_escape(const std::string& text) { return xml_escape(text); }

namespace {

constexpr const char* kCss = R"css(
:root { color-scheme: light; --ink: #1d1d1f; --muted: #5f6368; --line: #d9d9de; --accent: #0072b2; }
* { box-sizing: border-box; }
body { margin: 0; font: 16px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif;
  color: var(--ink); background: #f6f6f8; }
header { background: #101828; color: #fff; padding: 20px 24px; }
header h1 { margin: 0; font-size: 1.5rem; }
header p { margin: 4px 0 0; color: #c8ccd4; overflow-wrap: anywhere; }
nav { padding: 8px 24px; background: #fff; border-bottom: 1px solid var(--line); }
nav a { display: inline-block; margin: 2px 12px 2px 0; color: var(--accent); text-decoration: none; }
nav a.missing { color: var(--muted); }
main { max-width: 1400px; margin: 0 auto; padding: 12px; }
section { background: #fff; border: 1px solid var(--line); border-radius: 8px; margin: 12px 0;
  padding: 16px; }
section h2 { margin: 0 0 6px; font-size: 1.25rem; }
section p.intro { margin: 0 0 12px; color: var(--muted); }
.body { display: grid; grid-template-columns: minmax(0, 3fr) minmax(0, 2fr); gap: 16px;
  align-items: start; }
.figures { display: grid; grid-template-columns: repeat(auto-fit, minmax(min(100%, 420px), 1fr));
  gap: 12px; }
.body.wide { grid-template-columns: minmax(0, 1fr); }
.body.wide .figures { grid-template-columns: repeat(auto-fill, minmax(min(100%, 340px), 1fr)); }
.body.wide .side { display: grid; grid-template-columns: repeat(auto-fit, minmax(min(100%, 420px), 1fr));
  gap: 12px; align-items: start; }
figure { margin: 0; }
figure svg { width: 100%; height: auto; display: block; border: 1px solid #eee; }
figcaption { font-size: 0.85rem; color: var(--muted); margin-top: 4px; }
.side { min-width: 0; }
.table-wrap { overflow-x: auto; margin-bottom: 12px; }
table { border-collapse: collapse; font-size: 0.88rem; width: 100%; }
caption { text-align: left; font-weight: 600; padding-bottom: 4px; }
th, td { border-bottom: 1px solid var(--line); padding: 3px 8px; text-align: right;
  white-space: nowrap; }
th:first-child, td:first-child { text-align: left; }
th { background: #f1f3f6; }
pre { background: #f1f3f6; padding: 8px 10px; border-radius: 6px; overflow-x: auto;
  font-size: 0.82rem; margin: 0; white-space: pre-wrap; overflow-wrap: anywhere; }
.missing-note { color: var(--muted); border-left: 4px solid #e69f00; padding: 4px 12px; }
.problem-note { color: #8a1c1c; border-left: 4px solid #d55e00; padding: 4px 12px; }
footer { color: var(--muted); font-size: 0.85rem; padding: 12px 24px 32px; }
@media (max-width: 900px) {
  .body { grid-template-columns: minmax(0, 1fr); }
  header, nav { padding-left: 12px; padding-right: 12px; }
  main { padding: 6px; }
  section { padding: 10px; }
}
)css";

void render_table(std::string& out, const Table& t) {
  out += "<div class=\"table-wrap\"><table>";
  if (!t.caption.empty()) out += "<caption>" + html_escape(t.caption) + "</caption>";
  out += "<thead><tr>";
  for (const auto& h : t.header) out += "<th>" + html_escape(h) + "</th>";
  out += "</tr></thead><tbody>";
  for (const auto& row : t.rows) {
    out += "<tr>";
    for (const auto& c : row) out += "<td>" + html_escape(c) + "</td>";
    out += "</tr>";
  }
  out += "</tbody></table></div>\n";
}

}  // namespace

std::string render_html(const Page& page) {
  std::string out =
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
      "img-src data:; style-src 'unsafe-inline'\">\n";
  out += "<title>" + html_escape(page.title) + "</title>\n<style>" + kCss + "</style>\n";
  out += "</head>\n<body>\n<header><h1>" + html_escape(page.title) + "</h1>";
  if (!page.subtitle.empty()) out += "<p>" + html_escape(page.subtitle) + "</p>";
  out += "</header>\n<nav>";
  for (const Section& s : page.sections) {
    out += fmt::format("<a href=\"#{}\"{}>{}</a>", html_escape(s.id),
                       s.shown() ? "" : " class=\"missing\"", html_escape(s.title));
  }
  out += "</nav>\n<main>\n";
  for (const Section& s : page.sections) {
    out += fmt::format("<section id=\"{}\" class=\"{}\">\n<h2>{}</h2>\n", html_escape(s.id),
                       s.shown() ? "shown" : "absent", html_escape(s.title));
    if (!s.intro.empty()) out += "<p class=\"intro\">" + html_escape(s.intro) + "</p>\n";
    if (!s.problem.empty()) {
      out += "<p class=\"problem-note\">Could not show this section: " + html_escape(s.problem) +
             "</p>\n";
    }
    if (!s.missing.empty()) {
      out += "<p class=\"missing-note\">Not shown: missing ";
      for (std::size_t i = 0; i < s.missing.size(); ++i) {
        out += (i ? (i + 1 == s.missing.size() ? " and " : ", ") : "");
        out += "<code>" + html_escape(s.missing[i]) + "</code>";
      }
      out += ".</p>\n";
    }
    out += s.wide_figures ? "<div class=\"body wide\">\n<div class=\"figures\">\n"
                          : "<div class=\"body\">\n<div class=\"figures\">\n";
    for (const Figure& f : s.figures) {
      out += "<figure>\n" + f.svg;
      if (!f.caption.empty()) out += "<figcaption>" + html_escape(f.caption) + "</figcaption>";
      out += "</figure>\n";
    }
    out += "</div>\n<div class=\"side\">\n";
    for (const Table& t : s.tables) render_table(out, t);
    if (!s.commands.empty()) {
      out += "<pre><code>";
      for (const auto& c : s.commands) out += html_escape(c) + "\n";
      out += "</code></pre>\n";
    }
    out += "</div>\n</div>\n</section>\n";
  }
  out +=
      "</main>\n<footer>Made by <code>startrail report</code>: one file, no scripts, no "
      "network; plots are inline SVG.</footer>\n</body>\n</html>\n";
  return out;
}

}  // namespace startrail::report
