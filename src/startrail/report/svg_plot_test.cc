#include "startrail/report/svg_plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <string>
#include <vector>

#include "startrail/report/svg_check.h"

namespace startrail::report {
namespace {

// All values of attribute `name` on elements `tag` (in document order).
std::vector<double> attr_values(const std::string& svg, const std::string& tag,
                                const std::string& name) {
  std::vector<double> out;
  const std::regex element("<" + tag + "\\b[^>]*>");
  const std::regex attr("\\b" + name + "=\"([-0-9.]+)\"");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), element);
       it != std::sregex_iterator(); ++it) {
    const std::string e = it->str();
    std::smatch m;
    if (std::regex_search(e, m, attr)) out.push_back(std::stod(m[1].str()));
  }
  return out;
}

// The part of the SVG inside the clipped data group.
std::string data_group(const std::string& svg) {
  const auto a = svg.find("<g class=\"data\"");
  const auto b = svg.find("<rect class=\"frame\"");
  EXPECT_NE(a, std::string::npos);
  EXPECT_NE(b, std::string::npos);
  return svg.substr(a, b - a);
}

TEST(XmlEscape, EscapesMarkupAndDropsControlCharacters) {
  EXPECT_EQ(xml_escape("a<b & \"c\" > 'd'"), "a&lt;b &amp; &quot;c&quot; &gt; &#39;d&#39;");
  EXPECT_EQ(xml_escape(std::string("x\x01y\tz")), "xy\tz");
  EXPECT_EQ(xml_escape("σ (″) — °"), "σ (″) — °");  // UTF-8 passes through
}

TEST(Base64, MatchesRfc4648Vectors) {
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64(std::string("\xff\x00\x80", 3)), "/wCA");
}

TEST(NiceTicks, StepsOfOneTwoFive) {
  EXPECT_EQ(nice_ticks(0, 10, 5), (std::vector<double>{0, 2, 4, 6, 8, 10}));
  const auto small = nice_ticks(-0.3, 0.3, 6);
  const std::vector<double> expected = {-0.3, -0.2, -0.1, 0, 0.1, 0.2, 0.3};
  ASSERT_EQ(small.size(), expected.size());
  for (std::size_t i = 0; i < small.size(); ++i) EXPECT_NEAR(small[i], expected[i], 1e-12);
  const auto t = nice_ticks(0, 1023, 6);
  ASSERT_FALSE(t.empty());
  EXPECT_EQ(t.front(), 0);
  EXPECT_EQ(t[1] - t[0], 200);
  EXPECT_TRUE(nice_ticks(1, 1).empty());
  EXPECT_TRUE(nice_ticks(0, NAN).empty());
}

TEST(Fixed, NoNegativeZero) {
  EXPECT_EQ(fixed(-0.0001, 2), "0.00");
  EXPECT_EQ(fixed(-1.5, 1), "-1.5");
  EXPECT_EQ(fixed(NAN, 2), "0");
}

PlotOptions unit_square(bool y_down) {
  PlotOptions o;
  o.id = "t";
  o.x_label = "x (px)";
  o.y_label = "y (px)";
  o.x_min = 0;
  o.x_max = 10;
  o.y_min = 0;
  o.y_max = 10;
  o.y_down = y_down;
  return o;
}

TEST(SvgPlot, MapsDataCoordinatesOntoThePlotArea) {
  // No title, no legend: plot area x 70..622, y 10..374 of a 640 × 420 view box.
  for (bool y_down : {false, true}) {
    SvgPlot p(unit_square(y_down));
    p.scatter({0, 10, 5}, {0, 10, 5}, Style{}, "");
    const std::string svg = p.render();
    const std::string data = data_group(svg);
    const auto cx = attr_values(data, "circle", "cx");
    const auto cy = attr_values(data, "circle", "cy");
    ASSERT_EQ(cx.size(), 3u);
    EXPECT_DOUBLE_EQ(cx[0], 70);
    EXPECT_DOUBLE_EQ(cx[1], 622);
    EXPECT_DOUBLE_EQ(cx[2], 346);
    EXPECT_DOUBLE_EQ(cy[0], y_down ? 10 : 374);
    EXPECT_DOUBLE_EQ(cy[1], y_down ? 374 : 10);
    EXPECT_DOUBLE_EQ(cy[2], 192);
    EXPECT_EQ(check_svg(svg), "");
  }
}

TEST(SvgPlot, AxesHaveTicksLabelsAndUnits) {
  SvgPlot p(unit_square(false));
  p.line({0, 10}, {0, 10}, Style{}, "");
  const std::string svg = p.render();
  EXPECT_NE(svg.find(">x (px)</text>"), std::string::npos);
  EXPECT_NE(svg.find(">y (px)</text>"), std::string::npos);
  // Tick labels 0, 2, …, 10 on both axes.
  for (const char* t : {">0</text>", ">4</text>", ">10</text>"}) {
    EXPECT_NE(svg.find(t), std::string::npos) << t;
  }
  const std::string x_axis = svg.substr(svg.find("<g class=\"x-axis\""));
  EXPECT_EQ(attr_values(x_axis.substr(0, x_axis.find("</g>")), "text", "x").size(), 7u)
      << "6 tick labels + the axis label";
}

TEST(SvgPlot, EqualAspectGivesSquarePixels) {
  PlotOptions o;
  o.equal_aspect = true;
  o.y_down = true;
  SvgPlot p(o);
  p.scatter({0, 1023}, {0, 1023}, Style{}, "");
  const std::string data = data_group(p.render());
  const auto cx = attr_values(data, "circle", "cx");
  const auto cy = attr_values(data, "circle", "cy");
  ASSERT_EQ(cx.size(), 2u);
  EXPECT_NEAR(cx[1] - cx[0], cy[1] - cy[0], 0.02);
}

TEST(SvgPlot, SkipsNonFiniteValuesAndNeverWritesNan) {
  SvgPlot p(PlotOptions{});
  p.scatter({1, NAN, 3}, {1, 2, INFINITY}, Style{}, "s");
  p.line({0, 1, NAN, 3}, {0, 1, 2, 3}, Style{}, "l");
  p.error_bars({1, 2}, {1, NAN}, {NAN, 1}, Style{}, "e");
  p.histogram({1, NAN, 2}, 0, 3, 3, Style{}, "h");
  p.quiver({1, 2}, {1, 2}, {NAN, 1}, {0, 1}, 10, Style{}, "q");
  const std::string svg = p.render();
  EXPECT_EQ(p.skipped(), 2u + 1u + 1u + 1u + 1u);
  for (const char* bad : {"nan", "NaN", "inf"}) EXPECT_EQ(svg.find(bad), std::string::npos) << bad;
  EXPECT_EQ(check_svg(svg), "");
  // The broken line restarts with a move.
  EXPECT_NE(svg.find(R"(<path class="line" d="M)"), std::string::npos);
}

TEST(SvgPlot, HistogramBarHeightsFollowCounts) {
  PlotOptions o;
  o.y_min = 0;
  o.y_max = 4;
  o.x_min = 0;
  o.x_max = 4;
  SvgPlot p(o);
  // Bins [0,1) [1,2) [2,3) [3,4]: counts 1, 4, 0, 2 (5 is clamped into the last bin).
  p.histogram({0.5, 1.1, 1.2, 1.5, 1.9, 3.5, 5.0}, 0, 4, 4, Style{}, "");
  const std::string svg = p.render();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(svg, m, std::regex(R"(class="histogram" d="([^"]+))")));
  // Plot area y 10..374 for counts 4..0: 91 px per count.
  EXPECT_EQ(m[1].str(),
            "M70.00 374.00V283.00H208.00V10.00H346.00V374.00H484.00V192.00H622.00V374.00Z");
}

TEST(SvgPlot, QuiverDrawsScaledArrowsWithHeads) {
  SvgPlot p(unit_square(false));
  p.quiver({2}, {5}, {0.01}, {0}, 400, Style{}, "error ×400");
  const std::string svg = p.render();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(svg, m, std::regex(R"(class="quiver" d="([^"]+))")));
  // Shaft from x=2 to x=6 (0.01 × 400) at y=5: 55.2 px per unit; one legend row moves the
  // plot area's top from 10 to 36 px, so y=5 is at (36 + 374) / 2.
  EXPECT_EQ(m[1].str().substr(0, 28), "M180.40 205.00L401.20 205.00");
  const std::string d = m[1].str();
  EXPECT_EQ(std::count(d.begin(), d.end(), 'M'), 2) << "shaft + head";
  EXPECT_NE(svg.find(">error ×400</text>"), std::string::npos);
}

TEST(SvgPlot, ErrorBarsSpanMeanPlusMinusSpread) {
  SvgPlot p(unit_square(false));
  p.error_bars({5}, {5}, {1}, Style{}, "mean ± std");
  const std::string svg = p.render();
  // Plot area y 36..374 (one legend row): y = 4 → 238.80, y = 6 → 171.20.
  EXPECT_NE(svg.find("M346.00 238.80V171.20"), std::string::npos);
}

TEST(SvgPlot, LegendEscapesLabelsAndShowsEachSeries) {
  PlotOptions o;
  o.title = "A <b> & C";
  SvgPlot p(o);
  p.scatter({1}, {1}, Style{}, "x < 5");
  Style second;
  second.colour = category_colour(1);
  p.line({1, 2}, {1, 2}, second, "fit \"both\"");
  const std::string svg = p.render();
  const std::string legend = svg.substr(svg.find("<g class=\"legend\""));
  EXPECT_NE(legend.find(">x &lt; 5</text>"), std::string::npos);
  EXPECT_NE(legend.find(">fit &quot;both&quot;</text>"), std::string::npos);
  EXPECT_NE(svg.find("<title>A &lt;b&gt; &amp; C</title>"), std::string::npos);
  EXPECT_EQ(check_svg(svg), "");
}

TEST(SvgPlot, EmbedsAnImageAsBase64UnderTheMarks) {
  SvgPlot p(unit_square(true));
  p.image("\x89PNG", 0, 10, 0, 10, true);
  Style ring;
  ring.marker = Marker::kCircle;
  p.scatter({5}, {5}, ring, "");
  const std::string svg = p.render();
  const auto img =
      svg.find(R"(<image class="raster" x="70.00" y="10.00" width="552.00" height="364.00")");
  ASSERT_NE(img, std::string::npos);
  EXPECT_NE(svg.find("href=\"data:image/png;base64,iVBORw==\""), std::string::npos);
  EXPECT_LT(img, svg.find("<circle")) << "marks are drawn on top of the image";
}

TEST(SvgPlot, ColourByCategoryAndColourBar) {
  SvgPlot p(PlotOptions{});
  p.scatter_coloured({1, 2}, {1, 2}, {category_colour(0), category_colour(2)}, Style{});
  p.colour_bar({sequential_colour(0), sequential_colour(1)}, -1, 1, "a");
  const std::string svg = p.render();
  EXPECT_NE(svg.find(R"(fill="#0072b2")"), std::string::npos);
  EXPECT_NE(svg.find(R"(fill="#009e73")"), std::string::npos);
  EXPECT_NE(svg.find(R"(<stop offset="0.0000" stop-color="#440154"/>)"), std::string::npos);
  EXPECT_NE(svg.find(R"(<stop offset="1.0000" stop-color="#fde725"/>)"), std::string::npos);
  EXPECT_EQ(check_svg(svg), "");
}

TEST(SvgPlot, SameCallsGiveSameBytes) {
  auto make = [] {
    PlotOptions o;
    o.id = "d";
    o.title = "t";
    SvgPlot p(o);
    p.scatter({0.1, 0.2}, {1.0 / 3, 2.0 / 3}, Style{}, "a");
    p.histogram({0.1, 0.15}, 0, 1, 10, Style{}, "b");
    return p.render();
  };
  EXPECT_EQ(make(), make());
}

TEST(SvgPlot, EmptyPlotStillHasAxes) {
  const std::string svg = SvgPlot(PlotOptions{}).render();
  EXPECT_NE(svg.find("class=\"x-axis\""), std::string::npos);
  EXPECT_EQ(check_svg(svg), "");
}

TEST(SvgCheck, FindsUnbalancedTags) {
  EXPECT_EQ(check_svg("<svg><g></g></svg>"), "");
  EXPECT_NE(check_svg("<svg><g></svg>"), "");
  EXPECT_NE(check_svg("<svg><g>a & b</g></svg>"), "");
  EXPECT_NE(check_svg("<svg><text>1 < 2</text></svg>"), "");
}

}  // namespace
}  // namespace startrail::report
