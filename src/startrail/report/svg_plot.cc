#include "startrail/report/svg_plot.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace startrail::report {

std::string xml_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 && c != '\t' && c != '\n') break;
        out += c;
    }
  }
  return out;
}

std::string category_colour(std::size_t i) {
  // Okabe & Ito (2008), without black (the axes) and with the yellow last (weak on white).
  static constexpr std::array<const char*, 8> kPalette = {
      "#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#7f7f7f", "#c9b500"};
  return kPalette[i % kPalette.size()];
}

std::string fixed(double value, int decimals) {
  if (!std::isfinite(value)) return "0";
  std::string s = fmt::format("{:.{}f}", value, std::max(0, decimals));
  if (s.front() == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo)) return ticks;
  const double raw = (hi - lo) / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * mag;
    if (step >= raw) break;
  }
  const double first = std::ceil(lo / step - 1e-9);
  for (double k = first; k * step <= hi + 1e-9 * step; k += 1.0) {
    double t = k * step;
    if (std::abs(t) < 1e-12 * step) t = 0.0;
    ticks.push_back(t);
    if (ticks.size() > 100) break;
  }
  return ticks;
}

std::string base64(const std::string& bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) |
                       (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  const std::size_t rest = bytes.size() - i;
  if (rest > 0) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (rest == 2) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += rest == 2 ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

void sequential_rgb(double t, unsigned char rgb[3]) {
  // Piecewise-linear through five samples of matplotlib's viridis.
  static constexpr double kStops[5][3] = {
      {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  if (!std::isfinite(t)) t = 0;
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int k = std::min(3, static_cast<int>(t));
  const double f = t - k;
  for (int c = 0; c < 3; ++c) {
    rgb[c] = static_cast<unsigned char>(
        std::lround(kStops[k][c] + f * (kStops[k + 1][c] - kStops[k][c])));
  }
}

std::string sequential_colour(double t) {
  unsigned char rgb[3];
  sequential_rgb(t, rgb);
  return fmt::format("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2]);
}

// ---------------------------------------------------------------------------------------

namespace {
// Sizes in view-box px: a 640-wide plot shown 360 px wide on a phone still has ~8 px text.
constexpr double kFont = 14;       // axis labels, legend
constexpr double kTickFont = 13;   // tick labels
constexpr double kTitleFont = 16;  // title
constexpr double kLegendRow = 20;
std::string px(double v) { return fixed(v, 2); }
double text_width(const std::string& s, double font) {
  return 0.58 * font * static_cast<double>(s.size());
}
int tick_decimals(const std::vector<double>& ticks) {
  if (ticks.size() < 2) return 2;
  const double step = std::abs(ticks[1] - ticks[0]);
  return std::clamp(static_cast<int>(-std::floor(std::log10(step) + 1e-9)), 0, 8);
}
}  // namespace

struct SvgPlot::Frame {
  double left = 0, right = 0, top = 0, bottom = 0;  // plot area, screen px
  double xlo = 0, xhi = 1, ylo = 0, yhi = 1;
  bool y_down = false;
  double sx(double x) const { return left + (x - xlo) / (xhi - xlo) * (right - left); }
  double sy(double y) const {
    const double f = (y - ylo) / (yhi - ylo);
    return y_down ? top + f * (bottom - top) : bottom - f * (bottom - top);
  }
};

SvgPlot::SvgPlot(PlotOptions options) : opt_(std::move(options)) {}

void SvgPlot::Extent::add(double v) {
  if (!std::isfinite(v)) return;
  if (!any) {
    lo = hi = v;
    any = true;
  } else {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
}

bool SvgPlot::finite_pair(double x, double y) {
  if (std::isfinite(x) && std::isfinite(y)) return true;
  ++skipped_;
  return false;
}

namespace {
std::string style_attrs(const Style& s, bool fill) {
  std::string a = fill ? fmt::format(R"( fill="{}")", xml_escape(s.colour))
                       : fmt::format(R"( fill="none" stroke="{}" stroke-width="{}")",
                                     xml_escape(s.colour), px(s.width));
  if (s.opacity < 1.0) a += fmt::format(R"( opacity="{}")", fixed(s.opacity, 3));
  if (!fill && s.dashed) a += R"( stroke-dasharray="6 4")";
  return a;
}

void marker(std::string& out, Marker m, double x, double y, double r, const std::string& fill) {
  const std::string fill_attr = fill.empty() ? "" : fmt::format(R"( fill="{}")", fill);
  switch (m) {
    case Marker::kDot:
    case Marker::kCircle:
      out += fmt::format(R"(<circle cx="{}" cy="{}" r="{}"{}/>)", px(x), px(y), px(r), fill_attr);
      break;
    case Marker::kSquare:
      out += fmt::format(R"(<rect x="{}" y="{}" width="{}" height="{}"{}/>)", px(x - r), px(y - r),
                         px(2 * r), px(2 * r), fill_attr);
      break;
    case Marker::kCross:
      out += fmt::format(R"(<path d="M{} {}H{}M{} {}V{}"/>)", px(x - r), px(y), px(x + r), px(x),
                         px(y - r), px(y + r));
      break;
    case Marker::kX:
      out += fmt::format(R"(<path d="M{} {}L{} {}M{} {}L{} {}"/>)", px(x - r), px(y - r), px(x + r),
                         px(y + r), px(x - r), px(y + r), px(x + r), px(y - r));
      break;
  }
}

// The group attributes of a marker style: filled dots/squares, stroked outlines.
std::string marker_group(const Style& s) {
  const bool filled = s.marker == Marker::kDot || s.marker == Marker::kSquare;
  std::string a = filled ? fmt::format(R"( fill="{}")", xml_escape(s.colour))
                         : fmt::format(R"( fill="none" stroke="{}" stroke-width="{}")",
                                       xml_escape(s.colour), px(s.width));
  if (s.opacity < 1.0) a += fmt::format(R"( opacity="{}")", fixed(s.opacity, 3));
  return a;
}
}  // namespace

void SvgPlot::scatter(const std::vector<double>& x, const std::vector<double>& y,
                      const Style& style, const std::string& label) {
  std::vector<std::pair<double, double>> pts;
  const std::size_t n = std::min(x.size(), y.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite_pair(x[i], y[i])) continue;
    pts.emplace_back(x[i], y[i]);
    xe_.add(x[i]);
    ye_.add(y[i]);
  }
  layers_.push_back([pts, style](std::string& out, const Frame& f) {
    out += fmt::format(R"(<g class="scatter"{}>)", marker_group(style));
    for (const auto& [px_, py_] : pts)
      marker(out, style.marker, f.sx(px_), f.sy(py_), style.size, "");
    out += "</g>\n";
  });
  if (!label.empty()) legend_.push_back({style, label, false});
}

void SvgPlot::scatter_coloured(const std::vector<double>& x, const std::vector<double>& y,
                               const std::vector<std::string>& colours, const Style& style) {
  struct P {
    double x, y;
    std::string c;
  };
  std::vector<P> pts;
  const std::size_t n = std::min({x.size(), y.size(), colours.size()});
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite_pair(x[i], y[i])) continue;
    pts.push_back({x[i], y[i], xml_escape(colours[i])});
    xe_.add(x[i]);
    ye_.add(y[i]);
  }
  layers_.push_back([pts, style](std::string& out, const Frame& f) {
    out +=
        fmt::format(R"(<g class="scatter" stroke="#000000" stroke-width="0.5"{}>)",
                    style.opacity < 1.0 ? fmt::format(R"( opacity="{}")", fixed(style.opacity, 3))
                                        : std::string());
    for (const P& p : pts) marker(out, style.marker, f.sx(p.x), f.sy(p.y), style.size, p.c);
    out += "</g>\n";
  });
}

void SvgPlot::line(const std::vector<double>& x, const std::vector<double>& y, const Style& style,
                   const std::string& label) {
  std::vector<std::pair<double, double>> pts;  // NaN marks a break
  const std::size_t n = std::min(x.size(), y.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite_pair(x[i], y[i])) {
      pts.emplace_back(NAN, NAN);
      continue;
    }
    pts.emplace_back(x[i], y[i]);
    xe_.add(x[i]);
    ye_.add(y[i]);
  }
  layers_.push_back([pts, style](std::string& out, const Frame& f) {
    std::string d;
    bool pen = false;
    for (const auto& [a, b] : pts) {
      if (!std::isfinite(a)) {
        pen = false;
        continue;
      }
      d += fmt::format("{}{} {}", pen ? "L" : "M", px(f.sx(a)), px(f.sy(b)));
      pen = true;
    }
    if (d.empty()) return;
    out += fmt::format(R"(<path class="line" d="{}"{} stroke-linejoin="round"/>)", d,
                       style_attrs(style, false));
    out += "\n";
  });
  if (!label.empty()) legend_.push_back({style, label, true});
}

void SvgPlot::error_bars(const std::vector<double>& x, const std::vector<double>& y,
                         const std::vector<double>& err, const Style& style,
                         const std::string& label) {
  struct P {
    double x, y, e;
  };
  std::vector<P> pts;
  const std::size_t n = std::min({x.size(), y.size(), err.size()});
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite_pair(x[i], y[i])) continue;
    const double e = std::isfinite(err[i]) ? std::abs(err[i]) : 0.0;
    pts.push_back({x[i], y[i], e});
    xe_.add(x[i]);
    ye_.add(y[i] - e);
    ye_.add(y[i] + e);
  }
  layers_.push_back([pts, style](std::string& out, const Frame& f) {
    out += fmt::format(R"(<g class="errorbars" stroke="{}" stroke-width="{}" fill="{}">)",
                       xml_escape(style.colour), px(style.width), xml_escape(style.colour));
    for (const P& p : pts) {
      const double sx = f.sx(p.x), y0 = f.sy(p.y - p.e), y1 = f.sy(p.y + p.e);
      out += fmt::format(R"(<path d="M{} {}V{}M{} {}H{}M{} {}H{}"/>)", px(sx), px(y0), px(y1),
                         px(sx - 4), px(y0), px(sx + 4), px(sx - 4), px(y1), px(sx + 4));
      marker(out, style.marker, sx, f.sy(p.y), style.size, "");
    }
    out += "</g>\n";
  });
  if (!label.empty()) legend_.push_back({style, label, false});
}

void SvgPlot::histogram(const std::vector<double>& values, double lo, double hi, int bins,
                        const Style& style, const std::string& label) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) {
    hi = lo + 1.0;
    if (!std::isfinite(hi)) lo = 0.0, hi = 1.0;
  }
  bins = std::clamp(bins, 1, 1000);
  std::vector<double> counts(static_cast<std::size_t>(bins), 0.0);
  for (double v : values) {
    if (!std::isfinite(v)) {
      ++skipped_;
      continue;
    }
    auto k = static_cast<long>(std::floor((v - lo) / (hi - lo) * bins));
    k = std::clamp(k, 0L, static_cast<long>(bins - 1));
    counts[static_cast<std::size_t>(k)] += 1.0;
  }
  histogram_ = true;
  xe_.add(lo);
  xe_.add(hi);
  ye_.add(0.0);
  ye_.add(*std::max_element(counts.begin(), counts.end()));
  layers_.push_back([counts, lo, hi, style](std::string& out, const Frame& f) {
    const double w = (hi - lo) / static_cast<double>(counts.size());
    std::string d = fmt::format("M{} {}", px(f.sx(lo)), px(f.sy(0)));
    for (std::size_t k = 0; k < counts.size(); ++k) {
      const double x0 = lo + w * static_cast<double>(k);
      d += fmt::format("V{}H{}", px(f.sy(counts[k])), px(f.sx(x0 + w)));
    }
    d += fmt::format("V{}Z", px(f.sy(0)));
    out += fmt::format(
        R"(<path class="histogram" d="{}" fill="{}" fill-opacity="0.25" stroke="{}" stroke-width="{}"{}/>)",
        d, xml_escape(style.colour), xml_escape(style.colour), px(style.width),
        style.dashed ? R"( stroke-dasharray="6 4")" : "");
    out += "\n";
  });
  if (!label.empty()) {
    Style s = style;
    s.marker = Marker::kSquare;
    legend_.push_back({s, label, false});
  }
}

void SvgPlot::quiver(const std::vector<double>& x, const std::vector<double>& y,
                     const std::vector<double>& u, const std::vector<double>& v, double scale,
                     const Style& style, const std::string& label) {
  struct A {
    double x, y, x2, y2;
  };
  std::vector<A> arrows;
  const std::size_t n = std::min({x.size(), y.size(), u.size(), v.size()});
  for (std::size_t i = 0; i < n; ++i) {
    const double x2 = x[i] + scale * u[i], y2 = y[i] + scale * v[i];
    if (!finite_pair(x[i], y[i]) || !finite_pair(x2, y2)) continue;
    arrows.push_back({x[i], y[i], x2, y2});
    xe_.add(x[i]);
    ye_.add(y[i]);
    xe_.add(x2);
    ye_.add(y2);
  }
  layers_.push_back([arrows, style](std::string& out, const Frame& f) {
    std::string d;
    for (const A& a : arrows) {
      const double x0 = f.sx(a.x), y0 = f.sy(a.y), x1 = f.sx(a.x2), y1 = f.sy(a.y2);
      const double len = std::hypot(x1 - x0, y1 - y0);
      d += fmt::format("M{} {}L{} {}", px(x0), px(y0), px(x1), px(y1));
      if (len > 1.0) {  // head: two strokes of 30 % of the length (at most 6 px), ±25°
        const double h = std::min(6.0, 0.3 * len), ux = (x0 - x1) / len, uy = (y0 - y1) / len;
        const double c = std::cos(0.436), s = std::sin(0.436);
        d += fmt::format("M{} {}L{} {}L{} {}", px(x1 + h * (c * ux - s * uy)),
                         px(y1 + h * (s * ux + c * uy)), px(x1), px(y1),
                         px(x1 + h * (c * ux + s * uy)), px(y1 + h * (-s * ux + c * uy)));
      }
    }
    if (d.empty()) return;
    out += fmt::format(R"(<path class="quiver" d="{}"{} stroke-linecap="round"/>)", d,
                       style_attrs(style, false));
    out += "\n";
  });
  if (!label.empty()) legend_.push_back({style, label, true});
}

void SvgPlot::image(const std::string& png_bytes, double x0, double x1, double y0, double y1,
                    bool pixelated) {
  if (!finite_pair(x0, y0) || !finite_pair(x1, y1)) return;
  xe_.add(x0);
  xe_.add(x1);
  ye_.add(y0);
  ye_.add(y1);
  std::string uri = "data:image/png;base64," + base64(png_bytes);
  layers_.push_back([uri, x0, x1, y0, y1, pixelated](std::string& out, const Frame& f) {
    const double ax = f.sx(x0), bx = f.sx(x1), ay = f.sy(y0), by = f.sy(y1);
    out += fmt::format(
        R"(<image class="raster" x="{}" y="{}" width="{}" height="{}" preserveAspectRatio="none"{} href="{}"/>)",
        px(std::min(ax, bx)), px(std::min(ay, by)), px(std::abs(bx - ax)), px(std::abs(by - ay)),
        pixelated ? R"( style="image-rendering:pixelated")" : "", uri);
    out += "\n";
  });
}

void SvgPlot::legend_entry(const Style& style, const std::string& label, bool as_line) {
  legend_.push_back({style, label, as_line});
}

void SvgPlot::colour_bar(const std::vector<std::string>& stops, double lo, double hi,
                         const std::string& label) {
  bar_ = Bar{stops, lo, hi, label};
}

SvgPlot::Frame SvgPlot::frame() const {
  Frame f;
  f.y_down = opt_.y_down;
  const double w = opt_.width, h = opt_.height;
  // Legend rows above the plot area: entries flow left to right and wrap.
  int rows = legend_.empty() ? 0 : 1;
  double cursor = 0;
  for (const LegendItem& item : legend_) {
    const double iw = 30 + text_width(item.label, kFont) + 14;
    if (cursor > 0 && cursor + iw > w - 80) {
      ++rows;
      cursor = 0;
    }
    cursor += iw;
  }
  f.left = 70;
  f.right = w - (bar_ ? 84 : 18);
  f.top = (opt_.title.empty() ? 10 : 30) + rows * kLegendRow + (rows ? 6 : 0);
  f.bottom = h - 46;

  auto range = [](const Extent& e, std::optional<double> lo, std::optional<double> hi,
                  bool from_zero) {
    double a = e.any ? e.lo : 0.0, b = e.any ? e.hi : 1.0;
    if (!(b > a)) {
      const double d = std::abs(a) > 0 ? 0.1 * std::abs(a) : 1.0;
      a -= d;
      b += d;
    }
    const double pad = 0.04 * (b - a);
    if (!lo) a = (from_zero && a >= 0) ? 0.0 : a - pad;
    if (!hi) b += pad;
    return std::pair{lo.value_or(a), hi.value_or(b)};
  };
  std::tie(f.xlo, f.xhi) = range(xe_, opt_.x_min, opt_.x_max, false);
  std::tie(f.ylo, f.yhi) = range(ye_, opt_.y_min, opt_.y_max, histogram_);
  if (!(f.xhi > f.xlo)) f.xhi = f.xlo + 1;
  if (!(f.yhi > f.ylo)) f.yhi = f.ylo + 1;
  if (opt_.equal_aspect) {
    const double ux = (f.xhi - f.xlo) / (f.right - f.left);
    const double uy = (f.yhi - f.ylo) / (f.bottom - f.top);
    const double u = std::max(ux, uy);
    const double cx = 0.5 * (f.xlo + f.xhi), cy = 0.5 * (f.ylo + f.yhi);
    f.xlo = cx - 0.5 * u * (f.right - f.left);
    f.xhi = cx + 0.5 * u * (f.right - f.left);
    f.ylo = cy - 0.5 * u * (f.bottom - f.top);
    f.yhi = cy + 0.5 * u * (f.bottom - f.top);
  }
  return f;
}

std::string SvgPlot::render() const {
  const Frame f = frame();
  const std::string id = xml_escape(opt_.id);
  std::string out = fmt::format(
      R"(<svg xmlns="http://www.w3.org/2000/svg" class="plot" id="{}" viewBox="0 0 {} {}" )"
      R"(width="{}" height="{}" font-family="system-ui, -apple-system, 'Segoe UI', sans-serif" role="img">)",
      id, opt_.width, opt_.height, opt_.width, opt_.height);
  out += "\n";
  if (!opt_.title.empty()) out += fmt::format("<title>{}</title>\n", xml_escape(opt_.title));
  out += fmt::format(
      R"(<defs><clipPath id="{}-clip"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>)", id,
      px(f.left), px(f.top), px(f.right - f.left), px(f.bottom - f.top));
  if (bar_) {
    out += fmt::format(R"(<linearGradient id="{}-bar" x1="0" y1="1" x2="0" y2="0">)", id);
    for (std::size_t i = 0; i < bar_->stops.size(); ++i) {
      const double off = bar_->stops.size() > 1
                             ? static_cast<double>(i) / static_cast<double>(bar_->stops.size() - 1)
                             : 0.0;
      out += fmt::format(R"(<stop offset="{}" stop-color="{}"/>)", fixed(off, 4),
                         xml_escape(bar_->stops[i]));
    }
    out += "</linearGradient>";
  }
  out += "</defs>\n";
  out +=
      fmt::format(R"(<rect class="background" x="0" y="0" width="{}" height="{}" fill="#ffffff"/>)",
                  opt_.width, opt_.height);
  out += "\n";
  if (!opt_.title.empty()) {
    out += fmt::format(
        R"(<text class="title" x="{}" y="20" font-size="{}" font-weight="600" text-anchor="middle">{}</text>)",
        px(0.5 * opt_.width), kTitleFont, xml_escape(opt_.title));
    out += "\n";
  }

  // Grid and ticks.
  const std::vector<double> xt = nice_ticks(f.xlo, f.xhi, 7), yt = nice_ticks(f.ylo, f.yhi, 6);
  const int xd = tick_decimals(xt), yd = tick_decimals(yt);
  out += R"(<g class="grid" stroke="#e4e4e4" stroke-width="1">)";
  for (double t : xt)
    out += fmt::format(R"(<path d="M{} {}V{}"/>)", px(f.sx(t)), px(f.top), px(f.bottom));
  for (double t : yt)
    out += fmt::format(R"(<path d="M{} {}H{}"/>)", px(f.left), px(f.sy(t)), px(f.right));
  out += "</g>\n";

  // Data, clipped to the plot area.
  out += fmt::format(R"~(<g class="data" clip-path="url(#{}-clip)">)~", id);
  out += "\n";
  for (const Layer& layer : layers_) layer(out, f);
  out += "</g>\n";

  // Axes: frame, ticks, labels.
  out += fmt::format(
      R"(<rect class="frame" x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#333333" stroke-width="1"/>)",
      px(f.left), px(f.top), px(f.right - f.left), px(f.bottom - f.top));
  out += "\n";
  out += fmt::format(R"(<g class="x-axis" font-size="{}" text-anchor="middle" fill="#222222">)",
                     kTickFont);
  for (double t : xt) {
    out += fmt::format(R"(<path d="M{} {}v5" stroke="#333333"/><text x="{}" y="{}">{}</text>)",
                       px(f.sx(t)), px(f.bottom), px(f.sx(t)), px(f.bottom + 18), fixed(t, xd));
  }
  out += fmt::format(R"(<text class="axis-label" x="{}" y="{}" font-size="{}">{}</text>)",
                     px(0.5 * (f.left + f.right)), px(opt_.height - 8.0), kFont,
                     xml_escape(opt_.x_label));
  out += "</g>\n";
  out += fmt::format(R"(<g class="y-axis" font-size="{}" text-anchor="end" fill="#222222">)",
                     kTickFont);
  for (double t : yt) {
    out += fmt::format(R"(<path d="M{} {}h-5" stroke="#333333"/><text x="{}" y="{}">{}</text>)",
                       px(f.left), px(f.sy(t)), px(f.left - 8), px(f.sy(t) + 4), fixed(t, yd));
  }
  const double ly = 0.5 * (f.top + f.bottom);
  out += fmt::format(
      R"~(<text class="axis-label" x="16" y="{}" font-size="{}" text-anchor="middle" transform="rotate(-90 16 {})">{}</text>)~",
      px(ly), kFont, px(ly), xml_escape(opt_.y_label));
  out += "</g>\n";

  if (bar_) {
    const double bx = f.right + 14, bw = 14;
    out += fmt::format(
        R"~(<g class="colour-bar" font-size="{}" fill="#222222"><rect x="{}" y="{}" width="{}" height="{}" fill="url(#{}-bar)" stroke="#333333"/>)~",
        kTickFont, px(bx), px(f.top), px(bw), px(f.bottom - f.top), id);
    const std::vector<double> bt = nice_ticks(bar_->lo, bar_->hi, 5);
    const int bd = tick_decimals(bt);
    for (double t : bt) {
      const double y = f.bottom - (t - bar_->lo) / (bar_->hi - bar_->lo) * (f.bottom - f.top);
      out +=
          fmt::format(R"(<text x="{}" y="{}">{}</text>)", px(bx + bw + 4), px(y + 4), fixed(t, bd));
    }
    if (!bar_->label.empty()) {
      out += fmt::format(R"(<text x="{}" y="{}" text-anchor="middle">{}</text>)", px(bx + 10),
                         px(f.top - 6), xml_escape(bar_->label));
    }
    out += "</g>\n";
  }

  if (!legend_.empty()) {
    out += fmt::format(R"(<g class="legend" font-size="{}" fill="#222222">)", kFont);
    double x = f.left, y = (opt_.title.empty() ? 10 : 30) + 0.5 * kLegendRow;
    for (const LegendItem& item : legend_) {
      const double iw = 30 + text_width(item.label, kFont) + 14;
      if (x > f.left && x + iw > opt_.width - 10) {
        x = f.left;
        y += kLegendRow;
      }
      if (item.as_line) {
        out +=
            fmt::format(R"(<path d="M{} {}h22"{}/>)", px(x), px(y), style_attrs(item.style, false));
      } else {
        out += fmt::format("<g{}>", marker_group(item.style));
        marker(out, item.style.marker, x + 11, y, std::max(3.0, item.style.size), "");
        out += "</g>";
      }
      out += fmt::format(R"(<text x="{}" y="{}">{}</text>)", px(x + 28), px(y + 4.5),
                         xml_escape(item.label));
      x += iw;
    }
    out += "</g>\n";
  }
  out += "</svg>\n";
  return out;
}

}  // namespace startrail::report
