#pragma once
// A small SVG plot writer for reports: one x–y plot with axes (ticks, tick labels, axis
// labels with units), a title, a legend, and layers drawn in order: embedded PNG images
// (base64, e.g. a star map), heat maps, scatter markers, lines, error bars, histograms and
// vector (quiver) arrows. Colours by category come from a fixed palette.
//
// Why our own and not a library: the report must be one self-contained HTML file with no
// scripts, built by the C++ tool itself and reproducible byte for byte; Debian has no C++
// SVG plotting library, and the JavaScript ones (D3, Plotly, Vega) would put a script in
// the page. What a report needs is a few hundred lines.
//
// Output is deterministic (same calls → same bytes: fixed-precision numbers, no clocks, no
// random ids); all text is XML-escaped; points with a non-finite coordinate are skipped and
// counted (skipped()), so "nan" never reaches the SVG. Image-style axes (y down, as in
// startrail's pixel convention) and equal aspect are options.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace startrail::report {

// "&", "<", ">", '"' and "'" as XML entities; control characters other than tab/newline
// dropped (they are not allowed in XML 1.0).
std::string xml_escape(std::string_view text);

// Colour i of a fixed categorical palette (colour-blind friendly, Okabe–Ito order), as
// "#rrggbb"; cycles after 8.
std::string category_colour(std::size_t i);

// Numbers for SVG/HTML text: "%.*f" with the given decimals, "-0" printed as "0".
std::string fixed(double value, int decimals);

// Tick positions for [lo, hi]: steps of 1, 2 or 5 × 10^k, about `target` ticks.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);

enum class Marker { kDot, kCircle, kCross, kX, kSquare };

struct Style {
  std::string colour = "#0072b2";
  double width = 1.5;    // line width or marker stroke, px
  double size = 3.0;     // marker radius, px
  bool dashed = false;   // lines
  double opacity = 1.0;  // 0..1
  Marker marker = Marker::kDot;
};

struct PlotOptions {
  std::string id = "plot";  // unique within the page (clip path and gradient ids)
  std::string title;
  std::string x_label;  // with unit, e.g. "x (px)"
  std::string y_label;
  int width = 640;  // SVG view box, px
  int height = 420;
  bool y_down = false;        // y grows downwards (image coordinates)
  bool equal_aspect = false;  // one x unit as long as one y unit on screen
  // Axis ranges; unset = from the data (with 4 % padding; histograms start at 0).
  std::optional<double> x_min, x_max, y_min, y_max;
};

class SvgPlot {
 public:
  explicit SvgPlot(PlotOptions options);

  // Markers at (x[i], y[i]). An empty label gives no legend entry.
  void scatter(const std::vector<double>& x, const std::vector<double>& y, const Style& style,
               const std::string& label);
  // Per-point colours (e.g. by category); legend entries are added with legend_entry().
  void scatter_coloured(const std::vector<double>& x, const std::vector<double>& y,
                        const std::vector<std::string>& colours, const Style& style);
  // A polyline; a non-finite point breaks the line.
  void line(const std::vector<double>& x, const std::vector<double>& y, const Style& style,
            const std::string& label);
  // Marker at (x, y) with a vertical bar y ± err.
  void error_bars(const std::vector<double>& x, const std::vector<double>& y,
                  const std::vector<double>& err, const Style& style, const std::string& label);
  // Histogram of values over `bins` equal bins on [lo, hi] (values outside are counted in
  // the end bins), drawn as a filled step outline so several overlap readably.
  void histogram(const std::vector<double>& values, double lo, double hi, int bins,
                 const Style& style, const std::string& label);
  // Arrows from (x, y) to (x + scale·u, y + scale·v), in data units.
  void quiver(const std::vector<double>& x, const std::vector<double>& y,
              const std::vector<double>& u, const std::vector<double>& v, double scale,
              const Style& style, const std::string& label);
  // A PNG (its bytes) stretched over the data rectangle [x0, x1] × [y0, y1]; `pixelated`
  // shows its pixels as blocks (heat maps) instead of smoothing them (photos).
  void image(const std::string& png_bytes, double x0, double x1, double y0, double y1,
             bool pixelated = false);
  // A legend entry without data (e.g. for scatter_coloured categories).
  void legend_entry(const Style& style, const std::string& label, bool as_line = false);
  // A colour bar on the right for a heat map image, with its value range and label.
  void colour_bar(const std::vector<std::string>& stops, double lo, double hi,
                  const std::string& label);

  // The SVG element (no XML declaration; for inline use in HTML5 and standalone files).
  std::string render() const;
  // Points skipped because a coordinate was not finite.
  std::size_t skipped() const { return skipped_; }

 private:
  struct Frame;  // data → screen mapping, known once all data are in
  struct LegendItem {
    Style style;
    std::string label;
    bool as_line = false;
  };
  struct Extent {
    double lo = 0, hi = 0;
    bool any = false;
    void add(double v);
  };
  struct Bar {
    std::vector<std::string> stops;
    double lo = 0, hi = 0;
    std::string label;
  };
  using Layer = std::function<void(std::string& out, const Frame& frame)>;

  bool finite_pair(double x, double y);  // counts skipped points
  Frame frame() const;

  PlotOptions opt_;
  std::vector<Layer> layers_;
  std::vector<LegendItem> legend_;
  Extent xe_, ye_;
  bool histogram_ = false;
  std::size_t skipped_ = 0;
  std::optional<Bar> bar_;
};

// Base64 (RFC 4648, with padding) of bytes.
std::string base64(const std::string& bytes);

// Colour of t in [0, 1] on a perceptually ordered map (dark blue → yellow, viridis-like),
// "#rrggbb"; and the same as 8-bit RGB.
std::string sequential_colour(double t);
void sequential_rgb(double t, unsigned char rgb[3]);

}  // namespace startrail::report
