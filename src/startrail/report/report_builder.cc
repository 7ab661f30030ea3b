#include "startrail/report/report_builder.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <set>
#include <sstream>

#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/core/star_point.h"
#include "startrail/correct/corrected_point.h"
#include "startrail/evaluate/point_matching.h"
#include "startrail/evaluate/truth.h"
#include "startrail/geometry/rotation.h"
#include "startrail/image/image_io.h"
#include "startrail/image/render_png.h"
#include "startrail/report/model_file.h"
#include "startrail/report/png_bytes.h"
#include "startrail/report/svg_plot.h"
#include "startrail/track/star_trail.h"
#include "startrail/track/trajectory.h"

namespace startrail::report {
namespace fs = std::filesystem;

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kRadToArcsec = kRadToDeg * 3600.0;

std::string num(double v, int decimals = 4) {
  if (!std::isfinite(v)) return "–";
  return fixed(v, decimals);
}

double rms(const std::vector<double>& v) {
  if (v.empty()) return NAN;
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / static_cast<double>(v.size()));
}
double mean(const std::vector<double>& v) {
  if (v.empty()) return NAN;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  return v[k];
}
// A 1-2-5 number near v (for arrow scales).
double nice_number(double v) {
  if (!(v > 0) || !std::isfinite(v)) return 1;
  const double mag = std::pow(10.0, std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * mag >= v * 0.75) return m * mag;
  }
  return 10 * mag;
}

Style style(std::size_t category, Marker marker = Marker::kDot, double size = 3) {
  Style s;
  s.colour = category_colour(category);
  s.marker = marker;
  s.size = size;
  return s;
}

// Everything the sections read, loaded once; a file's problem is kept for its sections.
struct Inputs {
  fs::path dir;
  std::string label;  // the folder as the commands name it
  int width = 0, height = 0;

  template <typename T>
  struct Loaded {
    std::optional<T> value;
    std::string problem;  // present but unreadable
    bool present = false;
  };

  Loaded<nlohmann::json> metrics;
  Loaded<std::vector<StarPoint>> points;
  Loaded<std::vector<Trajectory>> tracks;
  Loaded<std::vector<TruthStar>> truth;
  Loaded<CsvTable> truth_frames;
  Loaded<EllipsoidModelFile> model;
  Loaded<CsvTable> rates;
  Loaded<nlohmann::json> summary;
  Loaded<CsvTable> table6, table7;  // experiment paper|transfer: attitude per frame, per method
  std::vector<std::pair<std::string, Loaded<std::vector<CorrectedPoint>>>> corrected;
  std::vector<std::pair<std::string, Loaded<CsvTable>>> attitude;  // "" = before correction
  std::vector<fs::path> frames;
  bool local_fits = false;  // the per-trajectory fits were made here, not read from model.json

  template <typename T, typename F>
  Loaded<T> load(const fs::path& rel, F reader) {
    Loaded<T> l;
    const fs::path p = dir / rel;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) return l;
    l.present = true;
    try {
      l.value = reader(p);
    } catch (const std::exception& e) {
      l.problem = e.what();
    }
    return l;
  }
};

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw Error(fmt::format("{}: cannot open", p.string()));
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(fmt::format("{}: not valid JSON: {}", p.string(), e.what()));
  }
}

// Names of files "<stem>_<method>.csv" in dir, plus "" for "<stem>.csv", sorted.
std::vector<std::string> method_files(const fs::path& dir, const std::string& stem) {
  std::vector<std::string> methods;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    if (name == stem + ".csv") {
      methods.emplace_back("");
    } else if (name.rfind(stem + "_", 0) == 0 && name.size() > stem.size() + 5 &&
               name.substr(name.size() - 4) == ".csv") {
      methods.push_back(name.substr(stem.size() + 1, name.size() - stem.size() - 5));
    }
  }
  std::sort(methods.begin(), methods.end());
  return methods;
}

Inputs load_inputs(const fs::path& dir, const std::string& label) {
  Inputs in;
  in.dir = dir;
  in.label = label;
  in.metrics = in.load<nlohmann::json>("metrics.json", read_json);
  in.points = in.load<std::vector<StarPoint>>("points.csv", read_star_points);
  in.tracks = in.load<std::vector<Trajectory>>("tracks.csv", read_trajectories);
  in.truth = in.load<std::vector<TruthStar>>("simulated/truth_stars.csv", read_truth_stars);
  in.truth_frames = in.load<CsvTable>("simulated/truth_frames.csv",
                                      [](const fs::path& p) { return CsvTable::read(p); });
  in.model = in.load<EllipsoidModelFile>("model.json", read_ellipsoid_model_file);
  in.rates = in.load<CsvTable>("rates.csv", [](const fs::path& p) { return CsvTable::read(p); });
  in.summary = in.load<nlohmann::json>("summary.json", read_json);
  in.table6 = in.load<CsvTable>("table6.csv", [](const fs::path& p) { return CsvTable::read(p); });
  in.table7 = in.load<CsvTable>("table7.csv", [](const fs::path& p) { return CsvTable::read(p); });
  for (const std::string& m : method_files(dir, "corrected")) {
    const std::string file = m.empty() ? "corrected.csv" : "corrected_" + m + ".csv";
    in.corrected.emplace_back(m.empty() ? "corrected.csv" : m,
                              in.load<std::vector<CorrectedPoint>>(file, read_corrected_points));
  }
  for (const std::string& m : method_files(dir, "attitude")) {
    const std::string file = m.empty() ? "attitude.csv" : "attitude_" + m + ".csv";
    in.attitude.emplace_back(m, in.load<CsvTable>(file, [](const fs::path& p) {
      CsvTable t = CsvTable::read(p);
      for (const char* c : {"frame", "q0", "q1", "q2", "q3"}) t.column(c);
      return t;
    }));
  }
  if (in.model.value && in.model.value->trajectories.empty() && in.tracks.value) {
    in.model.value->trajectories = fit_trajectories_for_display(*in.tracks.value);
    in.local_fits = true;
  }
  std::error_code ec;
  if (fs::is_directory(dir / "simulated", ec)) {
    try {
      in.frames = list_image_files(dir / "simulated");
    } catch (const Error&) {
      // points-only data sets have no frames
    }
  }
  // Image size: scenario.json, else a frame, else the points.
  try {
    if (fs::is_regular_file(dir / "simulated/scenario.json", ec)) {
      const auto j = read_json(dir / "simulated/scenario.json");
      in.width = j.at("camera").at("width").get<int>();
      in.height = j.at("camera").at("height").get<int>();
    }
  } catch (const std::exception&) {
    in.width = in.height = 0;
  }
  if (in.width <= 0 && in.points.value) {
    for (const StarPoint& p : *in.points.value) {
      in.width = std::max(in.width, static_cast<int>(std::ceil(p.x)) + 1);
      in.height = std::max(in.height, static_cast<int>(std::ceil(p.y)) + 1);
    }
  }
  return in;
}

// Adds what a section needs: false (and notes why) when something is missing or broken.
template <typename T>
bool need(Section& s, const Inputs::Loaded<T>& l, const std::string& name) {
  if (!l.present) {
    s.missing.push_back(name);
    return false;
  }
  if (!l.problem.empty()) {
    if (!s.problem.empty()) s.problem += "; ";
    s.problem += l.problem;
    return false;
  }
  return true;
}

PlotOptions image_plot(const Inputs& in, const std::string& id, const std::string& title) {
  PlotOptions o;
  o.id = id;
  o.title = title;
  o.x_label = "x (px)";
  o.y_label = "y (px, down)";
  o.y_down = true;
  o.equal_aspect = true;
  o.width = 620;
  o.height = 600;
  if (in.width > 0) {
    o.x_min = -0.5;
    o.x_max = in.width - 0.5;
    o.y_min = -0.5;
    o.y_max = in.height - 0.5;
  }
  return o;
}

std::string cmd_in(const Inputs& in, const std::string& c) {
  return fmt::format("cd {} && {}", in.label, c);
}
std::string report_cmd(const Inputs& in) { return "startrail report " + in.label; }

// ---------------------------------------------------------------------------------------
// Sections

Section run_section(const Inputs& in) {
  Section s;
  s.id = "run";
  s.title = "Run";
  s.intro = "What was run and the headline numbers against the simulator's truth.";
  s.commands = {"startrail demo --out " + in.label, report_cmd(in)};
  if (!need(s, in.metrics, "metrics.json")) return s;
  Table t;
  t.caption = "metrics.json";
  t.header = {"quantity", "value"};
  for (const auto& [k, v] : in.metrics.value->items()) {
    if (k == "format" || k == "version") continue;
    if (v.is_object()) {
      for (const auto& [k2, v2] : v.items()) {
        t.rows.push_back(
            {k + "." + k2, v2.is_number_float() ? num(v2.get<double>(), 4) : v2.dump()});
      }
    } else if (v.is_number_float()) {
      t.rows.push_back({k, num(v.get<double>(), 4)});
    } else if (v.is_string()) {
      t.rows.push_back({k, v.get<std::string>()});
    } else {
      t.rows.push_back({k, v.dump()});
    }
  }
  s.tables.push_back(t);
  // A small bar-like figure of the pipeline's yields keeps this section visual.
  PlotOptions o;
  o.id = "run-times";
  o.title = "Wall time per stage";
  o.x_label = "stage (1 simulate, 2 extract, 3 track)";
  o.y_label = "time (s)";
  o.height = 300;
  o.y_min = 0;
  SvgPlot p(o);
  const auto& secs = in.metrics.value->value("seconds", nlohmann::json::object());
  std::vector<double> x, y, e;
  int k = 1;
  for (const char* stage : {"simulate", "extract", "track"}) {
    if (secs.contains(stage) && secs[stage].is_number()) {
      x.push_back(k);
      y.push_back(secs[stage].get<double>());
      e.push_back(0);
    }
    ++k;
  }
  p.error_bars(x, y, e, style(0, Marker::kSquare, 6), "seconds");
  s.figures.push_back({p.render(), "From metrics.json (seconds)."});
  return s;
}

enum class FlagClass { kNone, kStreak, kBlended, kEdge, kSaturated, kFitFailed };
FlagClass flag_class(std::uint32_t f) {
  if (f & kFlagFitFailed) return FlagClass::kFitFailed;
  if (f & kFlagSaturated) return FlagClass::kSaturated;
  if (f & kFlagEdge) return FlagClass::kEdge;
  if (f & kFlagBlended) return FlagClass::kBlended;
  if (f & kFlagStreak) return FlagClass::kStreak;
  return FlagClass::kNone;
}
const char* flag_name(FlagClass c) {
  switch (c) {
    case FlagClass::kNone:
      return "no flag";
    case FlagClass::kStreak:
      return "streak fit";
    case FlagClass::kBlended:
      return "blended";
    case FlagClass::kEdge:
      return "edge";
    case FlagClass::kSaturated:
      return "saturated";
    case FlagClass::kFitFailed:
      return "fit failed";
  }
  return "?";
}

Section star_map_section(const Inputs& in, const ReportOptions& options) {
  Section s;
  s.id = "star-map";
  s.title = "Star map of one frame";
  s.intro =
      "The frame with the most detections, display-stretched (median sky black, asinh), with "
      "the detections as rings coloured by their flags and the true star positions (the "
      "simulated stars of truth_stars.csv, down to the scenario's magnitude limit) as open "
      "crosses.";
  s.commands = {cmd_in(in, "startrail extract simulated --out points.csv --overlay overlays/"),
                report_cmd(in)};
  if (in.frames.empty()) s.missing.push_back("simulated/frame_*.fits");
  if (!need(s, in.points, "points.csv") || in.frames.empty()) return s;
  const auto& pts = *in.points.value;
  std::map<int, int> per_frame;
  for (const StarPoint& p : pts) ++per_frame[p.frame];
  int frame = 0, best = -1;
  for (const auto& [f, n] : per_frame) {
    if (n > best && f >= 0 && static_cast<std::size_t>(f) < in.frames.size()) best = n, frame = f;
  }
  Image image;
  try {
    image = read_image(in.frames[static_cast<std::size_t>(frame)]);
  } catch (const std::exception& e) {
    s.problem = e.what();
    return s;
  }
  int shrink = options.star_map_shrink;
  if (shrink <= 0) shrink = std::max(1, (std::max(image.width, image.height) + 639) / 640);
  const RgbImage grey = render_grey(image);
  const std::string png = encode_png(shrink_average(grey, shrink));
  PlotOptions o =
      image_plot(in, "star-map",
                 fmt::format("Frame {} ({})", frame,
                             in.frames[static_cast<std::size_t>(frame)].filename().string()));
  o.x_min = -0.5;
  o.x_max = image.width - 0.5;
  o.y_min = -0.5;
  o.y_max = image.height - 0.5;
  SvgPlot p(o);
  p.image(png, -0.5, image.width - 0.5, -0.5, image.height - 0.5);
  std::size_t truth_n = 0;
  if (in.truth.value) {
    std::vector<double> tx, ty;
    for (const TruthStar& t : *in.truth.value) {
      if (t.frame != frame) continue;
      tx.push_back(t.x_mid);
      ty.push_back(t.y_mid);
    }
    truth_n = tx.size();
    Style ts;
    ts.colour = "#56b4e9";
    ts.marker = Marker::kReticle;
    ts.size = 9;
    ts.width = 1.5;
    p.scatter(tx, ty, ts, "truth (mid-exposure)");
  }
  std::map<FlagClass, std::pair<std::vector<double>, std::vector<double>>> by_class;
  for (const StarPoint& q : pts) {
    if (q.frame != frame) continue;
    auto& [x, y] = by_class[flag_class(q.flags)];
    x.push_back(q.x);
    y.push_back(q.y);
  }
  static const std::map<FlagClass, std::string> kColour = {
      {FlagClass::kNone, "#ffb000"},      {FlagClass::kStreak, "#00e08a"},
      {FlagClass::kBlended, "#ff5fd2"},   {FlagClass::kEdge, "#ff3b30"},
      {FlagClass::kSaturated, "#ffffff"}, {FlagClass::kFitFailed, "#a0a0ff"}};
  Table t;
  t.caption = fmt::format("Detections in frame {}", frame);
  t.header = {"flag", "detections"};
  for (const auto& [c, xy] : by_class) {
    Style ds;
    ds.colour = kColour.at(c);
    ds.marker = Marker::kCircle;
    ds.size = 9;
    ds.width = 2;
    p.scatter(xy.first, xy.second, ds, std::string("detection: ") + flag_name(c));
    t.rows.push_back({flag_name(c), std::to_string(xy.first.size())});
  }
  if (in.truth.value) t.rows.push_back({"true stars in the frame", std::to_string(truth_n)});
  s.tables.push_back(t);
  s.figures.push_back({p.render(), fmt::format("Picture shrunk {}× (block means).", shrink)});
  return s;
}

Section trajectories_section(const Inputs& in) {
  Section s;
  s.id = "trajectories";
  s.title = "Trajectories superimposed";
  s.intro =
      "Every trajectory's star points over all frames; with an ellipsoid model (model.json), "
      "its fitted curves of both directions, x = a·y² + b·y + c and y = a′·x² + b′·x + c′.";
  s.commands = {cmd_in(in, "startrail track points.csv --out tracks.csv --trail trail.png"),
                cmd_in(in, "startrail fit tracks.csv --out model.json"), report_cmd(in)};
  if (!need(s, in.tracks, "tracks.csv")) return s;
  const auto& tracks = *in.tracks.value;
  SvgPlot p(image_plot(in, "trajectories", "Star points of every trajectory"));
  Table t;
  t.caption = "Trajectories";
  t.header = {"id", "points", "frames", "HIP", "mean peak (ADU)"};
  std::map<int, std::size_t> colour_of;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const Trajectory& tr = tracks[i];
    colour_of[tr.id] = i;
    std::vector<double> x, y;
    double peak = 0;
    for (const StarPoint& q : tr.points) {
      x.push_back(q.x);
      y.push_back(q.y);
      peak += q.peak;
    }
    Style st = style(i, Marker::kDot, 1.8);
    p.scatter(x, y, st, i < 10 ? fmt::format("#{} ({} pts)", tr.id, tr.size()) : "");
    t.rows.push_back({std::to_string(tr.id), std::to_string(tr.size()),
                      fmt::format("{}–{}", tr.first_frame(), tr.last_frame()),
                      tr.points.empty() || tr.points.front().hip == 0
                          ? "–"
                          : std::to_string(tr.points.front().hip),
                      num(tr.points.empty() ? NAN : peak / static_cast<double>(tr.size()), 1)});
  }
  std::string caption = "Colours by trajectory id.";
  if (in.model.value) {
    bool any = false;
    for (const ModelTrajectory& mt : in.model.value->trajectories) {
      const auto it = std::find_if(tracks.begin(), tracks.end(),
                                   [&](const Trajectory& tr) { return tr.id == mt.id; });
      if (it == tracks.end() || it->points.empty()) continue;
      double xlo = 1e300, xhi = -1e300, ylo = 1e300, yhi = -1e300;
      for (const StarPoint& q : it->points) {
        xlo = std::min(xlo, q.x), xhi = std::max(xhi, q.x);
        ylo = std::min(ylo, q.y), yhi = std::max(yhi, q.y);
      }
      std::vector<double> ax, ay, bx, by;
      for (int k = 0; k <= 60; ++k) {
        const double yv = ylo + (yhi - ylo) * k / 60.0, xv = xlo + (xhi - xlo) * k / 60.0;
        const auto& c = mt.coefficients;  // a, b, c, a', b', c'
        ax.push_back(c[0] * yv * yv + c[1] * yv + c[2]);
        ay.push_back(yv);
        bx.push_back(xv);
        by.push_back(c[3] * xv * xv + c[4] * xv + c[5]);
      }
      Style fx = style(colour_of[mt.id]);
      fx.colour = "#000000";
      fx.width = 1;
      Style fy = fx;
      fy.dashed = true;
      p.line(ax, ay, fx, any ? "" : "fit x(y)");
      p.line(bx, by, fy, any ? "" : "fit y(x)");
      any = true;
    }
    caption += in.local_fits
                   ? " Black lines: parabola fits of both directions (solid x(y), dashed y(x)) "
                     "on all points of each trajectory of ≥ 20 points, made by the report "
                     "(model.json keeps the surfaces only)."
                   : " Black lines: the model's per-trajectory fits (solid x(y), dashed y(x)).";
  }
  s.figures.push_back({p.render(), caption});
  s.tables.push_back(t);
  return s;
}

// Errors of measured and corrected positions against the mid-exposure truth.
struct ErrorSample {
  double x = 0, y = 0;        // measured position
  double ex = 0, ey = 0;      // measured − truth
  double cx = NAN, cy = NAN;  // corrected − truth (NaN: no corrected value)
  double vmag = 0, time_s = 0;
  int trajectory = 0, frame = 0;
  bool corrected = false;
};

std::vector<ErrorSample> match_errors(const std::vector<StarPoint>& pts,
                                      const std::vector<TruthStar>& truth, int w, int h) {
  PointMatchOptions mo;
  mo.image_width = w;
  mo.image_height = h;
  const PointMatchReport r = match_points_to_truth(pts, truth, mo);
  std::vector<ErrorSample> out;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const long long ti = i < r.truth_index.size() ? r.truth_index[i] : -1;
    ErrorSample e;
    e.x = pts[i].x;
    e.y = pts[i].y;
    e.time_s = pts[i].time_s;
    e.frame = pts[i].frame;
    if (ti >= 0) {
      const TruthStar& t = truth[static_cast<std::size_t>(ti)];
      e.ex = pts[i].x - t.x_mid;
      e.ey = pts[i].y - t.y_mid;
      e.vmag = t.vmag;
    } else {
      e.ex = e.ey = NAN;
    }
    out.push_back(e);
  }
  return out;
}

void add_error_figures(Section& s, const Inputs& in, const std::string& id, const std::string& what,
                       const std::vector<ErrorSample>& es, bool with_after) {
  std::vector<double> x, y, ex, ey, cx, cy, eb, ea, mag, maga;
  for (const ErrorSample& e : es) {
    if (!std::isfinite(e.ex)) continue;
    x.push_back(e.x);
    y.push_back(e.y);
    ex.push_back(e.ex);
    ey.push_back(e.ey);
    eb.push_back(std::hypot(e.ex, e.ey));
    mag.push_back(e.vmag);
    if (with_after && e.corrected && std::isfinite(e.cx)) {
      cx.push_back(e.cx);
      cy.push_back(e.cy);
      ea.push_back(std::hypot(e.cx, e.cy));
      maga.push_back(e.vmag);
    } else {
      cx.push_back(NAN);
      cy.push_back(NAN);
    }
  }
  // Quiver: the median error drawn 3 % of the image width long.
  const double med = quantile(eb, 0.5);
  const double scale = nice_number(0.03 * std::max(in.width, 64) / std::max(med, 1e-6));
  SvgPlot q(image_plot(in, id + "-quiver", "Error vectors across the image"));
  Style before = style(1);
  before.width = 1.2;
  q.quiver(x, y, ex, ey, scale, before, fmt::format("before (×{})", fixed(scale, 0)));
  if (with_after) {
    Style after = style(0);
    after.width = 1.2;
    std::vector<double> ax, ay, aex, aey;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!std::isfinite(cx[i])) continue;
      ax.push_back(x[i]);
      ay.push_back(y[i]);
      aex.push_back(cx[i]);
      aey.push_back(cy[i]);
    }
    q.quiver(ax, ay, aex, aey, scale, after, fmt::format("after (×{})", fixed(scale, 0)));
  }
  s.figures.push_back({q.render(), fmt::format("{}: measured − true (mid-exposure) position, "
                                               "arrows magnified {}×.",
                                               what, fixed(scale, 0))});

  PlotOptions ho;
  ho.id = id + "-hist";
  ho.title = "Error distance";
  ho.x_label = "|error| (px)";
  ho.y_label = "star points";
  ho.height = 340;
  SvgPlot hist(ho);
  const double top = std::max(quantile(eb, 0.99), ea.empty() ? 0.0 : quantile(ea, 0.99));
  hist.histogram(eb, 0, top > 0 ? top : 1, 30, style(1), "before");
  if (with_after && !ea.empty()) hist.histogram(ea, 0, top > 0 ? top : 1, 30, style(0), "after");
  s.figures.push_back({hist.render(),
                       "Values above the 99th percentile are counted in the last "
                       "bin."});

  PlotOptions mo;
  mo.id = id + "-mag";
  mo.title = "Error vs magnitude";
  mo.x_label = "V magnitude (mag)";
  mo.y_label = "|error| (px)";
  mo.height = 340;
  mo.y_min = 0;
  SvgPlot m(mo);
  m.scatter(mag, eb, style(1, Marker::kDot, 2.5), "before");
  if (with_after && !ea.empty()) m.scatter(maga, ea, style(0, Marker::kX, 3), "after");
  s.figures.push_back({m.render(), ""});
}

Table error_table(const std::string& caption, const std::vector<ErrorSample>& es, bool with_after) {
  std::vector<double> eb, ea, ebx, eby, eax, eay;
  std::size_t corrected = 0, n = 0;
  for (const ErrorSample& e : es) {
    ++n;
    if (e.corrected) ++corrected;
    if (!std::isfinite(e.ex)) continue;
    eb.push_back(std::hypot(e.ex, e.ey));
    ebx.push_back(e.ex);
    eby.push_back(e.ey);
    if (with_after && e.corrected && std::isfinite(e.cx)) {
      ea.push_back(std::hypot(e.cx, e.cy));
      eax.push_back(e.cx);
      eay.push_back(e.cy);
    }
  }
  Table t;
  t.caption = caption;
  t.header = with_after ? std::vector<std::string>{"px", "before", "after"}
                        : std::vector<std::string>{"px", "measured"};
  auto row = [&](const std::string& name, double b, double a) {
    if (with_after) {
      t.rows.push_back({name, num(b), num(a)});
    } else {
      t.rows.push_back({name, num(b)});
    }
  };
  row("RMS distance", rms(eb), rms(ea));
  row("RMS x", rms(ebx), rms(eax));
  row("RMS y", rms(eby), rms(eay));
  row("mean distance", mean(eb), mean(ea));
  row("median distance", quantile(eb, 0.5), quantile(ea, 0.5));
  row("95th percentile", quantile(eb, 0.95), quantile(ea, 0.95));
  t.rows.push_back({"points matched to truth", std::to_string(eb.size()),
                    with_after ? std::to_string(ea.size()) : ""});
  if (with_after) {
    t.rows.push_back({"fraction corrected", "",
                      num(n ? static_cast<double>(corrected) / static_cast<double>(n) : NAN, 3)});
  }
  if (!with_after) t.rows.back().pop_back();
  return t;
}

// Two or more correction methods (e.g. corrected.csv or corrected_ellipsoid.csv from the
// ellipsoid model and corrected_kinematic.csv) side by side: each method's own corrected
// points, and the points that every method corrected, so that a method that corrects only
// the easy points does not look better than it is.
Section methods_compared_section(
    const Inputs& in,
    const std::vector<std::pair<std::string, std::vector<ErrorSample>>>& by_method) {
  Section s;
  s.id = "methods-compared";
  s.title = "Correction methods side by side";
  s.intro =
      "Error after correction of every method against the same mid-exposure truth; 'common' "
      "counts only the star points (trajectory, frame) that every method corrected.";
  s.commands = {report_cmd(in)};
  using Key = std::pair<int, int>;  // trajectory, frame
  std::map<Key, std::size_t> corrected_by;
  for (const auto& [method, es] : by_method) {
    for (const ErrorSample& e : es) {
      if (e.corrected && std::isfinite(e.cx)) ++corrected_by[{e.trajectory, e.frame}];
    }
  }
  Table t;
  t.caption = "|error| after correction (px)";
  t.header = {"method", "corrected", "RMS", "median", "95th pct", "RMS common"};
  std::vector<double> before;  // measured error of the common points (same for all methods)
  PlotOptions ho;
  ho.id = "methods-compared-hist";
  ho.title = "Error distance after correction, common points";
  ho.x_label = "|error| (px)";
  ho.y_label = "star points";
  ho.height = 340;
  std::vector<std::vector<double>> common_after;
  for (const auto& [method, es] : by_method) {
    std::vector<double> all, common;
    std::size_t n = 0;
    for (const ErrorSample& e : es) {
      if (!e.corrected || !std::isfinite(e.cx)) continue;
      ++n;
      const double d = std::hypot(e.cx, e.cy);
      all.push_back(d);
      if (corrected_by[{e.trajectory, e.frame}] == by_method.size()) {
        common.push_back(d);
        if (&es == &by_method.front().second) before.push_back(std::hypot(e.ex, e.ey));
      }
    }
    t.rows.push_back({method, std::to_string(n), num(rms(all)), num(quantile(all, 0.5)),
                      num(quantile(all, 0.95)), num(rms(common))});
    common_after.push_back(std::move(common));
  }
  t.rows.push_back(
      {"before (measured)", std::to_string(before.size()), "", "", "", num(rms(before))});
  s.tables.push_back(t);
  if (before.empty()) {
    s.problem = "no star point was corrected by every method";
    return s;
  }
  double top = quantile(before, 0.99);
  for (const auto& c : common_after) top = std::max(top, quantile(c, 0.99));
  if (!(top > 0)) top = 1;
  SvgPlot hist(ho);
  hist.histogram(before, 0, top, 30, style(1), "before");
  for (std::size_t i = 0; i < by_method.size(); ++i) {
    hist.histogram(common_after[i], 0, top, 30, style(i == 0 ? 0 : i + 1), by_method[i].first);
  }
  s.figures.push_back(
      {hist.render(), fmt::format("{} star points corrected by every method; values above the "
                                  "99th percentile are counted in the last bin.",
                                  before.size())});
  PlotOptions mo;
  mo.id = "methods-compared-mag";
  mo.title = "Error after correction vs magnitude, common points";
  mo.x_label = "V magnitude (mag)";
  mo.y_label = "|error| (px)";
  mo.height = 340;
  mo.y_min = 0;
  SvgPlot m(mo);
  static const Marker kMarks[] = {Marker::kDot, Marker::kX, Marker::kCross, Marker::kSquare};
  for (std::size_t i = 0; i < by_method.size(); ++i) {
    std::vector<double> mag, err;
    for (const ErrorSample& e : by_method[i].second) {
      if (!e.corrected || !std::isfinite(e.cx)) continue;
      if (corrected_by[{e.trajectory, e.frame}] != by_method.size()) continue;
      mag.push_back(e.vmag);
      err.push_back(std::hypot(e.cx, e.cy));
    }
    m.scatter(mag, err, style(i == 0 ? 0 : i + 1, kMarks[i % 4], 3), by_method[i].first);
  }
  s.figures.push_back({m.render(), ""});
  return s;
}

std::vector<Section> error_sections(const Inputs& in) {
  std::vector<Section> out;
  Section base;
  base.title = "Error before and after correction";
  base.intro =
      "Star point errors against the simulator's mid-exposure truth (what attitude needs), "
      "matched within 3 px per frame.";
  if (in.corrected.empty()) {
    Section s = base;
    s.id = "errors";
    s.commands = {cmd_in(in,
                         "startrail correct tracks.csv --model model.json --out "
                         "corrected.csv"),
                  report_cmd(in)};
    s.missing.push_back("corrected.csv (or corrected_<method>.csv)");
    // Today's data: the measured centroids alone.
    if (in.points.value && in.truth.value) {
      Section m = base;
      m.id = "errors-measured";
      m.title = "Centroid error (before correction)";
      m.commands = {cmd_in(in,
                           "startrail evaluate points points.csv --truth "
                           "simulated/truth_stars.csv"),
                    report_cmd(in)};
      const auto es = match_errors(*in.points.value, *in.truth.value, in.width, in.height);
      add_error_figures(m, in, "errors-measured", "points.csv", es, false);
      m.tables.push_back(error_table("points.csv against truth", es, false));
      out.push_back(m);
    }
    out.push_back(s);
    return out;
  }
  std::vector<std::pair<std::string, std::vector<ErrorSample>>> by_method;
  for (const auto& [method, loaded] : in.corrected) {
    Section s = base;
    const std::string file = method == "corrected.csv" ? method : "corrected_" + method + ".csv";
    s.id = "errors-" + (method == "corrected.csv" ? std::string("corrected") : method);
    s.title = fmt::format("Error before and after correction: {}", method);
    s.commands = {cmd_in(in, fmt::format("startrail correct tracks.csv {}--out {}",
                                         method == "corrected.csv" ? "--model model.json "
                                                                   : "--method " + method + " ",
                                         file)),
                  cmd_in(in, fmt::format("startrail evaluate corrected {} --truth "
                                         "simulated/truth_stars.csv",
                                         file)),
                  report_cmd(in)};
    if (!need(s, loaded, file) || !need(s, in.truth, "simulated/truth_stars.csv")) {
      out.push_back(s);
      continue;
    }
    const auto& cps = *loaded.value;
    std::vector<StarPoint> pts;
    for (const CorrectedPoint& c : cps) pts.push_back(c.point);
    auto es = match_errors(pts, *in.truth.value, in.width, in.height);
    std::map<std::string, std::size_t> status;
    for (std::size_t i = 0; i < cps.size(); ++i) {
      ++status[std::string(to_string(cps[i].status))];
      es[i].trajectory = cps[i].trajectory;
      es[i].corrected = cps[i].status == CorrectionStatus::kCorrected;
      if (std::isfinite(es[i].ex)) {
        es[i].cx = cps[i].x_corr - (cps[i].point.x - es[i].ex);
        es[i].cy = cps[i].y_corr - (cps[i].point.y - es[i].ey);
      }
    }
    add_error_figures(s, in, s.id, file, es, true);
    s.tables.push_back(
        error_table(file + " against truth (corrected points only after)", es, true));
    Table st;
    st.caption = "Correction status";
    st.header = {"status", "points"};
    for (const auto& [k, v] : status) st.rows.push_back({k, std::to_string(v)});
    s.tables.push_back(st);
    out.push_back(s);
    by_method.emplace_back(method, std::move(es));
  }
  if (by_method.size() >= 2) out.push_back(methods_compared_section(in, by_method));
  return out;
}

Section residuals_section(const Inputs& in) {
  Section s;
  s.id = "residuals";
  s.title = "Residuals vs time per trajectory";
  s.intro =
      "Measured − true position of every tracked point, split along the direction of motion "
      "(along-track) and across it; a curve fit constrains only the across-track part.";
  s.commands = {cmd_in(in, "startrail track points.csv --out tracks.csv"), report_cmd(in)};
  if (!need(s, in.tracks, "tracks.csv") || !need(s, in.truth, "simulated/truth_stars.csv")) {
    return s;
  }
  PlotOptions ao;
  ao.id = "residuals-along";
  ao.title = "Along-track residual";
  ao.x_label = "time (s)";
  ao.y_label = "along-track error (px)";
  ao.height = 340;
  PlotOptions co = ao;
  co.id = "residuals-across";
  co.title = "Across-track residual";
  co.y_label = "across-track error (px)";
  SvgPlot pa(ao), pc(co);
  Table t;
  t.caption = "Per trajectory (px)";
  t.header = {"id", "points", "RMS along", "RMS across"};
  const auto& tracks = *in.tracks.value;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const Trajectory& tr = tracks[i];
    const auto es = match_errors(tr.points, *in.truth.value, in.width, in.height);
    std::vector<double> tt, along, across;
    for (std::size_t k = 0; k < tr.points.size(); ++k) {
      const std::size_t a = k > 0 ? k - 1 : k, b = k + 1 < tr.points.size() ? k + 1 : k;
      double dx = tr.points[b].x - tr.points[a].x, dy = tr.points[b].y - tr.points[a].y;
      const double len = std::hypot(dx, dy);
      if (!(len > 0) || !std::isfinite(es[k].ex)) {
        tt.push_back(NAN);
        along.push_back(NAN);
        across.push_back(NAN);
        continue;
      }
      dx /= len, dy /= len;
      tt.push_back(tr.points[k].time_s);
      along.push_back(es[k].ex * dx + es[k].ey * dy);
      across.push_back(-es[k].ex * dy + es[k].ey * dx);
    }
    Style st = style(i);
    st.width = 1.2;
    const std::string label = i < 10 ? fmt::format("#{}", tr.id) : "";
    pa.line(tt, along, st, label);
    pc.line(tt, across, st, label);
    std::vector<double> fa, fc;
    for (std::size_t k = 0; k < tt.size(); ++k) {
      if (std::isfinite(along[k])) fa.push_back(along[k]), fc.push_back(across[k]);
    }
    t.rows.push_back(
        {std::to_string(tr.id), std::to_string(tr.size()), num(rms(fa)), num(rms(fc))});
  }
  s.figures.push_back({pa.render(), "Gaps: points not matched to a true star."});
  s.figures.push_back({pc.render(), ""});
  s.tables.push_back(t);
  return s;
}

Section model_section(const Inputs& in) {
  Section s;
  s.id = "model";
  s.title = "Ellipsoid model: the six coefficient surfaces";
  s.wide_figures = true;
  s.intro =
      "Each trajectory coefficient κ ∈ {a, b, c, a′, b′, c′} as a quadratic surface over the "
      "image, κ(x, y) = k·x² + m·y² + n·x·y + p·x + q·y + l, with the trajectories' "
      "representative points coloured by their own κ on the same scale (a point that differs "
      "from the surface beneath it is a misfit).";
  s.commands = {cmd_in(in, "startrail fit tracks.csv --out model.json"), report_cmd(in)};
  if (!need(s, in.model, "model.json")) return s;
  const EllipsoidModelFile& m = *in.model.value;
  const double w = in.width > 0 ? in.width : 1024, h = in.height > 0 ? in.height : 1024;
  static const char* kCoefficientNames[6] = {"a", "b", "c", "a′", "b′", "c′"};
  Table t;
  t.caption = "Surfaces κ = k·x² + m·y² + n·x·y + p·x + q·y + l (x, y in px)";
  t.header = {"κ", "k", "m", "n", "p", "q", "l", "RMS residual"};
  for (int c = 0; c < 6; ++c) {
    const auto& sc = m.surfaces[static_cast<std::size_t>(c)];
    auto eval = [&](double x, double y) {
      return sc[0] * x * x + sc[1] * y * y + sc[2] * x * y + sc[3] * x + sc[4] * y + sc[5];
    };
    constexpr int kGrid = 48;
    std::vector<double> v(kGrid * kGrid);
    double lo = 1e300, hi = -1e300;
    for (int gy = 0; gy < kGrid; ++gy) {
      for (int gx = 0; gx < kGrid; ++gx) {
        const double val = eval((gx + 0.5) * w / kGrid - 0.5, (gy + 0.5) * h / kGrid - 0.5);
        v[static_cast<std::size_t>(gy * kGrid + gx)] = val;
        lo = std::min(lo, val), hi = std::max(hi, val);
      }
    }
    std::vector<double> rx, ry, rv, res;
    for (const ModelTrajectory& mt : m.trajectories) {
      rx.push_back(mt.x_rep);
      ry.push_back(mt.y_rep);
      const double k = mt.coefficients[static_cast<std::size_t>(c)];
      rv.push_back(k);
      res.push_back(k - eval(mt.x_rep, mt.y_rep));
      lo = std::min(lo, k), hi = std::max(hi, k);
    }
    if (!(hi > lo)) hi = lo + 1;
    RgbImage heat(kGrid, kGrid);
    for (std::size_t i = 0; i < v.size(); ++i) {
      sequential_rgb((v[i] - lo) / (hi - lo), &heat.rgb[3 * i]);
    }
    PlotOptions o =
        image_plot(in, fmt::format("model-{}", c), fmt::format("κ = {}", kCoefficientNames[c]));
    o.width = 420;
    o.height = 400;
    o.x_min = -0.5;
    o.x_max = w - 0.5;
    o.y_min = -0.5;
    o.y_max = h - 0.5;
    SvgPlot p(o);
    p.image(encode_png(heat), -0.5, w - 0.5, -0.5, h - 0.5, true);
    std::vector<std::string> colours;
    for (double k : rv) colours.push_back(sequential_colour((k - lo) / (hi - lo)));
    Style ps;
    ps.size = 7;
    p.scatter_coloured(rx, ry, colours, ps);
    Style legend_marker;
    legend_marker.colour = "#777777";
    legend_marker.marker = Marker::kDot;
    legend_marker.size = 5;
    p.legend_entry(legend_marker, "representative points");
    std::vector<std::string> stops;
    for (int k = 0; k <= 8; ++k) stops.push_back(sequential_colour(k / 8.0));
    p.colour_bar(stops, lo, hi, kCoefficientNames[c]);
    s.figures.push_back({p.render(), in.local_fits
                                         ? "Points: representative points of parabola fits on all "
                                           "points of each trajectory (≥ 20 points), made here."
                                         : ""});
    std::vector<std::string> row = {kCoefficientNames[c]};
    for (double x : sc) row.push_back(fmt::format("{:.4g}", x));
    row.push_back(fmt::format("{:.3g}", rms(res)));
    t.rows.push_back(row);
  }
  s.tables.push_back(t);
  return s;
}

// Truth per frame: time, quaternion, rate.
struct TruthFrame {
  double time_s = 0;
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
};
std::map<long long, TruthFrame> truth_frames(const CsvTable& t) {
  std::map<long long, TruthFrame> out;
  const std::size_t f = t.column("frame"), ts = t.column("time_s"), q0 = t.column("q0"),
                    q1 = t.column("q1"), q2 = t.column("q2"), q3 = t.column("q3"),
                    wx = t.column("wx"), wy = t.column("wy"), wz = t.column("wz");
  for (std::size_t r = 0; r < t.rows(); ++r) {
    TruthFrame tf;
    tf.time_s = t.number(r, ts);
    tf.q = Eigen::Quaterniond(t.number(r, q0), t.number(r, q1), t.number(r, q2), t.number(r, q3));
    tf.w = {t.number(r, wx), t.number(r, wy), t.number(r, wz)};
    out[t.integer(r, f)] = tf;
  }
  return out;
}

Section rate_section(const Inputs& in) {
  Section s;
  s.id = "rate";
  s.title = "Angular rate vs truth";
  s.intro =
      "The sensor-frame angular velocity of the kinematic model (rates.csv: wx, wy, wz with "
      "their σ, rad/s) against the simulator's truth (truth_frames.csv: wx, wy, wz); frames "
      "the model flags as misfit are drawn as crosses and left out of the statistics.";
  s.commands = {cmd_in(in,
                       "startrail correct tracks.csv --method kinematic --camera "
                       "simulated/scenario.json --out corrected_kinematic.csv --rates "
                       "rates.csv"),
                report_cmd(in)};
  if (!need(s, in.rates, "rates.csv") || !need(s, in.truth_frames, "simulated/truth_frames.csv")) {
    return s;
  }
  try {
    const auto truth = truth_frames(*in.truth_frames.value);
    const CsvTable& r = *in.rates.value;
    const std::size_t f = r.column("frame"), ts = r.column("time_s"), wx = r.column("wx"),
                      wy = r.column("wy"), wz = r.column("wz");
    // Optional columns of the kinematic model's file: the rate's σ and the misfit flag.
    const bool with_sigma =
        r.has_column("sigma_wx") && r.has_column("sigma_wy") && r.has_column("sigma_wz");
    const std::size_t sx = with_sigma ? r.column("sigma_wx") : 0,
                      sy = with_sigma ? r.column("sigma_wy") : 0,
                      sz = with_sigma ? r.column("sigma_wz") : 0;
    const bool with_misfit = r.has_column("misfit");
    const std::size_t mf = with_misfit ? r.column("misfit") : 0;
    std::vector<double> t, est[3], tru[3], err[3], norm[3], sig[3], tm, estm[3];
    std::size_t misfits = 0;
    for (std::size_t i = 0; i < r.rows(); ++i) {
      const auto it = truth.find(r.integer(i, f));
      if (it == truth.end()) continue;
      const double e[3] = {r.number(i, wx), r.number(i, wy), r.number(i, wz)};
      if (with_misfit && r.integer(i, mf) != 0) {
        ++misfits;
        tm.push_back(r.number(i, ts));
        for (int k = 0; k < 3; ++k) estm[k].push_back(e[k] * kRadToDeg);
        continue;
      }
      t.push_back(r.number(i, ts));
      const double sg[3] = {with_sigma ? r.number(i, sx) : NAN, with_sigma ? r.number(i, sy) : NAN,
                            with_sigma ? r.number(i, sz) : NAN};
      for (int k = 0; k < 3; ++k) {
        est[k].push_back(e[k] * kRadToDeg);
        tru[k].push_back(it->second.w[k] * kRadToDeg);
        err[k].push_back((e[k] - it->second.w[k]) * kRadToArcsec);
        if (sg[k] > 0) {
          sig[k].push_back(sg[k] * kRadToArcsec);
          norm[k].push_back((e[k] - it->second.w[k]) / sg[k]);
        }
      }
    }
    if (t.empty() && tm.empty()) throw Error("rates.csv: no frame in common with truth_frames.csv");
    PlotOptions o;
    o.id = "rate";
    o.title = "Angular rate components";
    o.x_label = "time (s)";
    o.y_label = "ω (°/s)";
    o.height = 360;
    SvgPlot p(o);
    PlotOptions eo = o;
    eo.id = "rate-error";
    eo.title = "Rate error (estimated − true)";
    eo.y_label = "error (″/s)";
    SvgPlot pe(eo);
    static const char* kAxis[3] = {"x", "y", "z"};
    Table tab;
    tab.caption = fmt::format("Rate error (″/s), {} frames{}", t.size(),
                              misfits ? fmt::format(", {} misfit frames left out", misfits) : "");
    tab.header = {"axis", "mean", "RMS", "median σ", "RMS (error / σ)"};
    for (int k = 0; k < 3; ++k) {
      Style es = style(static_cast<std::size_t>(k));
      Style ts2 = es;
      ts2.dashed = true;
      ts2.width = 1;
      p.line(t, tru[k], ts2, fmt::format("true ω{}", kAxis[k]));
      p.scatter(t, est[k], style(static_cast<std::size_t>(k), Marker::kDot, 2),
                fmt::format("estimated ω{}", kAxis[k]));
      if (!tm.empty()) {
        p.scatter(tm, estm[k], style(static_cast<std::size_t>(k), Marker::kX, 4),
                  fmt::format("misfit ω{}", kAxis[k]));
      }
      if (sig[k].size() == t.size() && !t.empty()) {
        // ±σ of the estimate around its error: an error inside its bar is as good as the
        // model says it is.
        Style eb = es;
        eb.width = 0.8;
        pe.error_bars(t, err[k], sig[k], eb, fmt::format("ω{} ± σ", kAxis[k]));
      } else {
        pe.line(t, err[k], es, fmt::format("ω{}", kAxis[k]));
      }
      tab.rows.push_back({kAxis[k], num(mean(err[k]), 3), num(rms(err[k]), 3),
                          num(quantile(sig[k], 0.5), 3), num(rms(norm[k]), 2)});
    }
    s.figures.push_back({p.render(), "Dashed: truth; dots: estimated."});
    s.figures.push_back(
        {pe.render(), with_sigma ? "Bars: ±1σ of the estimate (rates.csv sigma_w*); an RMS of "
                                   "error / σ near 1 means the σ are honest."
                                 : ""});
    s.tables.push_back(tab);
  } catch (const Error& e) {
    s.problem = e.what();
  }
  return s;
}

Section attitude_section(const Inputs& in) {
  Section s;
  s.id = "attitude";
  s.title = "Attitude error vs frame, before and after correction";
  s.intro =
      "Angle between the estimated and the true boresight (cross-boresight) and the twist "
      "about it (roll), per frame; 'before' from the measured points (attitude.csv), 'after' "
      "from each method's corrected points (attitude_<method>.csv).";
  s.commands = {cmd_in(in,
                       "startrail attitude points.csv --camera simulated/scenario.json "
                       "--out attitude.csv"),
                cmd_in(in,
                       "startrail evaluate attitude attitude.csv --truth "
                       "simulated/truth_frames.csv"),
                report_cmd(in)};
  if (in.attitude.empty()) s.missing.push_back("attitude.csv");
  if (!need(s, in.truth_frames, "simulated/truth_frames.csv") || in.attitude.empty()) return s;
  try {
    const auto truth = truth_frames(*in.truth_frames.value);
    PlotOptions o;
    o.id = "attitude-cross";
    o.title = "Cross-boresight error";
    o.x_label = "frame";
    o.y_label = "cross-boresight error (″)";
    o.height = 360;
    o.y_min = 0;
    PlotOptions ro = o;
    ro.id = "attitude-roll";
    ro.title = "Roll error";
    ro.y_label = "roll error (″)";
    ro.y_min.reset();
    SvgPlot pc(o), pr(ro);
    Table tab;
    tab.caption = "Attitude error (″)";
    tab.header = {"input", "frames", "RMS cross", "RMS roll"};
    std::size_t k = 0;
    for (const auto& [method, loaded] : in.attitude) {
      const std::string file = method.empty() ? "attitude.csv" : "attitude_" + method + ".csv";
      if (!need(s, loaded, file)) continue;
      const CsvTable& a = *loaded.value;
      const std::size_t f = a.column("frame"), q0 = a.column("q0"), q1 = a.column("q1"),
                        q2 = a.column("q2"), q3 = a.column("q3");
      const long long st = a.has_column("status") ? static_cast<long long>(a.column("status")) : -1;
      std::vector<double> fr, cross, roll;
      for (std::size_t i = 0; i < a.rows(); ++i) {
        const auto it = truth.find(a.integer(i, f));
        if (it == truth.end()) continue;
        if (st >= 0) {
          const std::string& status = a.text(i, static_cast<std::size_t>(st));
          if (status != "ok" && status != "solved" && status != "tracked" &&
              status != "lost_in_space" && status != "lis")
            continue;
        }
        const double w0 = a.number(i, q0, true), w1 = a.number(i, q1, true),
                     w2 = a.number(i, q2, true), w3 = a.number(i, q3, true);
        const double norm = std::sqrt(w0 * w0 + w1 * w1 + w2 * w2 + w3 * w3);
        if (!(norm > 0.5) || !std::isfinite(norm)) continue;
        const AttitudeError e =
            attitude_error(Eigen::Quaterniond(w0, w1, w2, w3).normalized(), it->second.q);
        fr.push_back(static_cast<double>(a.integer(i, f)));
        cross.push_back(e.cross_boresight_arcsec);
        roll.push_back(e.roll_arcsec);
      }
      const std::string label = method.empty() ? "before (measured points)" : "after: " + method;
      Style ls = style(k == 0 ? 1 : k - 1 == 0 ? 0 : k);
      ls.width = 1.2;
      pc.line(fr, cross, ls, label);
      pr.line(fr, roll, ls, label);
      tab.rows.push_back({label, std::to_string(fr.size()), num(rms(cross), 2), num(rms(roll), 2)});
      ++k;
    }
    if (tab.rows.empty()) return s;
    s.figures.push_back({pc.render(), ""});
    s.figures.push_back({pr.render(), ""});
    s.tables.push_back(tab);
  } catch (const Error& e) {
    s.problem = e.what();
  }
  return s;
}

// summary.json: experiments over seeds. Accepted shapes (statistics are {"mean", "std"}):
// - `experiment sweep` ("startrail.sweep-summary"): {"cells": [{"snr_db", "level",
//   "fit_trajectories_max", "methods": {<method>: {<metric>: stat}}}]};
// - a list of levels under "levels" | "noise_levels" | "rows" | "results": [{<level key>,
//   <metric>: stat}];
// - `experiment paper|transfer` ("startrail.experiment-summary"): the metrics at the top level.
Section experiments_section(const Inputs& in) {
  Section s;
  s.id = "experiments";
  s.title = "Experiments over seeds";
  s.intro = "Mean over the seeds with ±1 standard deviation as error bars, per noise level.";
  s.commands = {"startrail experiment sweep --seeds 20 --out " + in.label,
                "startrail experiment paper --seeds 20 --out " + in.label, report_cmd(in)};
  if (!need(s, in.summary, "summary.json")) return s;
  const nlohmann::json& j = *in.summary.value;
  struct Rec {
    double x;
    std::string level, series, metric;
    double mean, sd;
    std::string group;  // SNR reference (sweep: image_power, mean_peak): one plot per group
  };
  std::vector<Rec> recs;
  std::string x_name = "level";
  auto stats = [&](const nlohmann::json& obj, double x, const std::string& level,
                   const std::string& series, const std::string& group = std::string()) {
    for (const auto& [k, v] : obj.items()) {
      if (v.is_object() && v.contains("mean") && v["mean"].is_number()) {
        const double sd = v.contains("std") && v["std"].is_number() ? v["std"].get<double>() : 0;
        recs.push_back({x, level, series, k, v["mean"].get<double>(), sd, group});
      }
    }
  };
  static const char* kLevelKeys[] = {"snr_db", "noise_snr_db", "noise_level", "noise_sigma",
                                     "noise",  "level",        "sigma"};
  auto level_x = [&](const nlohmann::json& o, std::size_t i) {
    for (const char* k : kLevelKeys) {
      if (o.contains(k) && o[k].is_number()) {
        x_name = k;
        return o[k].get<double>();
      }
    }
    return static_cast<double>(i);
  };
  if (j.contains("cells") && j["cells"].is_array()) {
    std::size_t i = 0;
    for (const auto& c : j["cells"]) {
      if (!c.is_object()) continue;
      const double x = level_x(c, i++);
      const std::string level = c.value("level", fixed(x, 1));
      const int jmax = c.value("fit_trajectories_max", 0);
      if (c.contains("methods") && c["methods"].is_object()) {
        for (const auto& [m, st] : c["methods"].items()) {
          stats(st, x, level, jmax > 0 ? fmt::format("{}, J ≤ {}", m, jmax) : m,
                c.value("snr_reference", std::string()));
        }
      }
    }
  } else {
    const nlohmann::json* list = nullptr;
    for (const char* key : {"levels", "noise_levels", "rows", "results"}) {
      if (j.contains(key) && j[key].is_array()) list = &j[key];
    }
    if (list) {
      std::size_t i = 0;
      for (const auto& lv : *list) {
        if (!lv.is_object()) continue;
        const double x = level_x(lv, i++);
        stats(lv, x, fixed(x, 1), "");
      }
    } else {
      stats(j, 0, j.value("experiment", std::string("run")),
            j.contains("main") ? j["main"].value("method", std::string()) : "");
    }
  }
  if (recs.empty()) {
    s.problem = "summary.json: no statistic {\"mean\", \"std\"} found";
    return s;
  }
  Table tab;
  tab.caption = "summary.json (mean ± std over seeds)";
  tab.header = {"level", "series", "metric", "mean ± std"};
  for (const Rec& r : recs) {
    tab.rows.push_back(
        {r.level, r.series, r.metric, fmt::format("{} ± {}", num(r.mean), num(r.sd))});
  }
  s.tables.push_back(tab);
  std::set<double> xs;
  for (const Rec& r : recs) xs.insert(r.x);
  if (xs.size() > 1) {
    // One plot per SNR reference and headline metric (an SNR in dB means a different noise
    // under each reference), a series per method (and J).
    std::vector<std::string> groups;
    for (const Rec& r : recs) {
      if (std::find(groups.begin(), groups.end(), r.group) == groups.end())
        groups.push_back(r.group);
    }
    const double step = 0.012 * (*xs.rbegin() - *xs.begin());
    for (const std::string& group : groups)
      for (const char* metric :
           {"rms_before_px", "rms_after_px", "rms_all_after_px", "fraction_corrected"}) {
        std::map<std::string, std::vector<const Rec*>> by_series;
        std::vector<std::string> order;
        for (const Rec& r : recs) {
          if (r.metric != metric || r.group != group) continue;
          if (!by_series.count(r.series)) order.push_back(r.series);
          by_series[r.series].push_back(&r);
        }
        if (by_series.empty()) continue;
        PlotOptions o;
        o.id = std::string("experiments-") + (group.empty() ? "" : group + "-") + metric;
        o.title = group.empty() ? std::string(metric) : fmt::format("{} ({} SNR)", metric, group);
        o.x_label =
            x_name == "snr_db" ? (group.empty() ? "SNR (dB)" : group + " SNR (dB)") : x_name;
        o.y_label =
            std::string(metric).find("_px") != std::string::npos ? "RMS error (px)" : "fraction";
        o.height = 380;
        SvgPlot p(o);
        std::size_t k = 0;
        for (const std::string& name : order) {
          std::vector<double> x, y, e;
          for (const Rec* r : by_series[name])
            x.push_back(r->x), y.push_back(r->mean), e.push_back(r->sd);
          Style st = style(k++, Marker::kDot, 4);
          // Series at the same level side by side, so their bars do not hide each other.
          const double shift =
              step * (static_cast<double>(k) - 0.5 * static_cast<double>(order.size() + 1));
          for (double& v : x) v += shift;
          p.error_bars(x, y, e, st, name.empty() ? metric : name);
        }
        s.figures.push_back({p.render(), "Series at one level are drawn slightly apart."});
      }
  } else {
    PlotOptions o;
    o.id = "experiments-metrics";
    o.title = "Errors over seeds";
    o.x_label = "metric (see table)";
    o.y_label = "px";
    o.height = 360;
    SvgPlot p(o);
    std::vector<double> x, y, e;
    int k = 0;
    for (const Rec& r : recs) {
      if (r.metric.size() < 3 || r.metric.substr(r.metric.size() - 3) != "_px") continue;
      x.push_back(++k);
      y.push_back(r.mean);
      e.push_back(r.sd);
      Style st = style(static_cast<std::size_t>(k - 1), Marker::kDot, 5);
      p.error_bars({static_cast<double>(k)}, {r.mean}, {r.sd}, st,
                   fmt::format("{}: {}", k, r.metric));
    }
    if (k > 0) s.figures.push_back({p.render(), ""});
  }
  return s;
}

// table7.csv / table6.csv of `experiment paper|transfer`: the paper's Tables 6–7 over seeds.
Section experiment_attitude_section(const Inputs& in) {
  Section s;
  s.id = "experiment-attitude";
  s.title = "Attitude before and after correction over seeds (the paper's Tables 6–7)";
  s.intro =
      "Attitude error against truth from the same matched stars and weights, before "
      "correction and after each method (mean ± std over seeds of each seed's RMS over its "
      "frames), then one seed's error angle per frame. The paper's Table 7 metric is the mean "
      "absolute error per quaternion component; 'reduction' is its relative change (negative = "
      "worse after correction).";
  s.commands = {"startrail experiment paper --seeds 20 --out " + in.label, report_cmd(in)};
  if (!need(s, in.table7, "table7.csv")) return s;
  try {
    const CsvTable& t = *in.table7.value;
    const std::size_t c_ds = t.column("dataset"), c_m = t.column("method"),
                      c_seeds = t.column("seeds"), c_solved = t.column("fraction_solved");
    auto col = [&](const std::string& name) { return t.column(name); };
    struct Rms {
      std::size_t before_mean, before_std, after_mean, after_std;
    };
    auto rms_cols = [&](const std::string& what) {
      return Rms{col(what + "_rms_before_arcsec_mean"), col(what + "_rms_before_arcsec_std"),
                 col(what + "_rms_after_arcsec_mean"), col(what + "_rms_after_arcsec_std")};
    };
    const Rms total = rms_cols("total"), cross = rms_cols("cross"), roll = rms_cols("roll");
    const std::size_t q_before = col("q_before_mean"), q_after = col("q_after_mean"),
                      q_red = col("q_reduction_percent");
    Table tab;
    tab.caption = "Table 7 equivalent: mean over seeds (± std); error angles in arcsec";
    tab.header = {"data set",         "method",          "seeds",         "solved",
                  "mean |Δq| before", "mean |Δq| after", "reduction %",   "RMS before (″)",
                  "RMS after (″)",    "cross after (″)", "roll after (″)"};
    std::vector<std::string> datasets;
    for (std::size_t i = 0; i < t.rows(); ++i) {
      const std::string& ds = t.text(i, c_ds);
      if (std::find(datasets.begin(), datasets.end(), ds) == datasets.end()) datasets.push_back(ds);
      auto pm = [&](std::size_t m, std::size_t sd) {
        return fmt::format("{} ± {}", num(t.number(i, m, true), 3), num(t.number(i, sd, true), 3));
      };
      tab.rows.push_back(
          {ds, t.text(i, c_m), t.text(i, c_seeds), num(t.number(i, c_solved), 3),
           fmt::format("{:.3g}", t.number(i, q_before, true)),
           fmt::format("{:.3g}", t.number(i, q_after, true)), num(t.number(i, q_red, true), 1),
           pm(total.before_mean, total.before_std), pm(total.after_mean, total.after_std),
           pm(cross.after_mean, cross.after_std), pm(roll.after_mean, roll.after_std)});
    }
    // Per data set: the RMS error of each input (0 = uncorrected, then the methods), total,
    // cross-boresight and roll side by side.
    for (const std::string& ds : datasets) {
      std::vector<std::string> names = {"uncorrected"};
      std::vector<std::size_t> rows;
      for (std::size_t i = 0; i < t.rows(); ++i) {
        if (t.text(i, c_ds) != ds) continue;
        rows.push_back(i);
        names.push_back(t.text(i, c_m));
      }
      std::string legend;
      for (std::size_t k = 0; k < names.size(); ++k)
        legend += fmt::format("{}{} {}", k ? ", " : "", k, names[k]);
      PlotOptions o;
      o.id = "experiment-attitude-" + ds;
      o.title = fmt::format("Attitude error RMS, data set {}", ds);
      o.x_label = legend;
      o.y_label = "RMS error (″)";
      o.height = 380;
      o.y_min = 0;
      SvgPlot p(o);
      std::size_t k = 0;
      for (const auto& [what, c] : {std::pair<const char*, Rms>{"total", total},
                                    {"cross-boresight", cross},
                                    {"roll", roll}}) {
        std::vector<double> x = {0.0 + 0.1 * (static_cast<double>(k) - 1)},
                            y = {t.number(rows.front(), c.before_mean, true)},
                            e = {t.number(rows.front(), c.before_std, true)};
        for (std::size_t r = 0; r < rows.size(); ++r) {
          x.push_back(static_cast<double>(r + 1) + 0.1 * (static_cast<double>(k) - 1));
          y.push_back(t.number(rows[r], c.after_mean, true));
          e.push_back(t.number(rows[r], c.after_std, true));
        }
        p.error_bars(x, y, e, style(k++, Marker::kDot, 4), what);
      }
      s.figures.push_back({p.render(), "Mean over seeds; bars ±1 std."});
    }
    s.tables.push_back(tab);
  } catch (const Error& e) {
    s.problem = e.what();
    return s;
  }
  // Table 6: one seed's error angle per frame (the first seed and data set in the file).
  if (!in.table6.present || !in.table6.value) return s;
  try {
    const CsvTable& t = *in.table6.value;
    if (t.rows() == 0) return s;
    const std::size_t c_seed = t.column("seed"), c_ds = t.column("dataset"),
                      c_frame = t.column("frame");
    const std::string seed = t.text(0, c_seed), ds = t.text(0, c_ds);
    std::vector<std::pair<std::string, std::size_t>> series = {
        {"uncorrected", t.column("err_before_arcsec")}};
    for (const std::string& h : t.header()) {
      const std::string pre = "err_after_", post = "_arcsec";
      if (h.rfind(pre, 0) == 0 && h.size() > pre.size() + post.size() &&
          h.substr(h.size() - post.size()) == post)
        series.emplace_back(h.substr(pre.size(), h.size() - pre.size() - post.size()), t.column(h));
    }
    PlotOptions o;
    o.id = "experiment-attitude-frames";
    o.title = fmt::format("Error angle per frame, seed {}, data set {}", seed, ds);
    o.x_label = "frame";
    o.y_label = "error angle (″)";
    o.height = 380;
    o.y_min = 0;
    SvgPlot p(o);
    std::size_t k = 0;
    for (const auto& [name, c] : series) {
      std::vector<double> x, y;
      for (std::size_t i = 0; i < t.rows(); ++i) {
        if (t.text(i, c_seed) != seed || t.text(i, c_ds) != ds) continue;
        x.push_back(static_cast<double>(t.integer(i, c_frame)));
        y.push_back(t.number(i, c, true));
      }
      Style ls = style(k++);
      ls.width = 1.2;
      p.line(x, y, ls, name);
    }
    s.figures.push_back({p.render(), "table6.csv, rows of one seed."});
  } catch (const Error& e) {
    s.problem = e.what();
  }
  return s;
}

}  // namespace

ReportResult build_report(const fs::path& dir, const ReportOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(fmt::format("{}: not a folder", dir.string()));
  const std::string label = options.dir_label.empty() ? dir.string() : options.dir_label;
  const Inputs in = load_inputs(dir, label);
  ReportResult r;
  r.page.title = "startrail report";
  r.page.subtitle = label;
  if (in.metrics.value && in.metrics.value->contains("preset")) {
    const auto& m = *in.metrics.value;
    r.page.subtitle =
        fmt::format("{} — preset '{}', {} frames, seed {}", label,
                    m.value("preset", std::string("?")), m.value("frames", 0), m.value("seed", 0));
  }
  auto& secs = r.page.sections;
  // An `experiment` folder holds only its tables and summary: the sections of a demo run's
  // files would all say "missing".
  const bool experiment_only = !in.points.present && !in.metrics.present && in.summary.present;
  if (!experiment_only) {
    secs.push_back(run_section(in));
    secs.push_back(star_map_section(in, options));
    secs.push_back(trajectories_section(in));
    for (Section& s : error_sections(in)) secs.push_back(std::move(s));
    secs.push_back(model_section(in));
    secs.push_back(residuals_section(in));
    secs.push_back(rate_section(in));
    secs.push_back(attitude_section(in));
  }
  secs.push_back(experiments_section(in));
  if (in.table7.present) secs.push_back(experiment_attitude_section(in));
  for (const Section& s : secs) {
    if (s.shown()) {
      r.shown.push_back(s.title);
    } else {
      std::string why;
      for (const auto& m : s.missing) why += (why.empty() ? "missing " : ", ") + m;
      if (!s.problem.empty()) why += (why.empty() ? "" : "; ") + s.problem;
      r.missing.push_back(s.title + ": " + why);
    }
  }
  r.html = render_html(r.page);
  return r;
}

ReportResult write_report(const fs::path& dir, const fs::path& out, const ReportOptions& options) {
  ReportResult r = build_report(dir, options);
  AtomicFile f(out.empty() ? dir / "report.html" : out);
  f.stream() << r.html;
  f.commit();
  return r;
}

ReportResult write_report(const fs::path& dir, const fs::path& out, const std::string& dir_label) {
  ReportOptions o;
  o.dir_label = dir_label;
  return write_report(dir, out, o);
}

}  // namespace startrail::report
