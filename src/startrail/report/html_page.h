#pragma once
// The report page: one self-contained HTML5 file (inline CSS and SVG, pictures as data URIs,
// no scripts, no external resources; a Content-Security-Policy forbids any request), laid
// out for a laptop (plots beside their tables) and a phone (one column).
#include <string>
#include <vector>

namespace startrail::report {

struct Table {
  std::string caption;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // plain text; escaped when written
};

struct Figure {
  std::string svg;      // an <svg> element (svg_plot.h)
  std::string caption;  // plain text
};

struct Section {
  std::string id;     // HTML id (letters, digits, '-')
  std::string title;  // plain text
  std::string intro;  // plain text: what the plots show
  std::vector<Figure> figures;
  std::vector<Table> tables;
  std::vector<std::string> commands;  // shell commands that reproduce the inputs and figures
  // Why the section has no plots: the input files that are missing, or a problem reading
  // them. Empty = the section is complete.
  std::vector<std::string> missing;
  std::string problem;
  // Many figures of one kind (the six coefficient surfaces): the figures take the whole
  // width, two or three per row on a laptop, with the tables below them.
  bool wide_figures = false;
  bool shown() const { return missing.empty() && problem.empty() && !figures.empty(); }
};

struct Page {
  std::string title;
  std::string subtitle;  // e.g. the folder the report was made from
  std::vector<Section> sections;
};

// The HTML of the page. Deterministic (no date or absolute path unless given in the texts).
std::string render_html(const Page& page);

// HTML text escaping (same entities as xml_escape).
std::string html_escape(const std::string& text);

}  // namespace startrail::report
