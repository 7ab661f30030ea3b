// startrail track: star points (CSV) -> trajectories (CSV) and a star-trail picture (PNG).
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>

#include "startrail/cli/commands.h"
#include "startrail/cli/option_checks.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/core/star_point.h"
#include "startrail/image/image_io.h"
#include "startrail/image/render_png.h"
#include "startrail/track/star_trail.h"
#include "startrail/track/tracker.h"
#include "startrail/track/trajectory.h"

namespace startrail::cli {

namespace {

// Star-trail picture limits: an RGB picture takes 3 bytes per pixel, so at most
// kMaxTrailPixels * 3 = 192 MiB (plus one float max-stack of the frames for --images).
constexpr int kMaxTrailSide = 16384;
constexpr long long kMaxTrailPixels = 64LL << 20;

struct TrackArgs {
  std::string points;
  std::string out;
  std::string trail;
  std::string images;
  bool overlay = false;
  int width = 0, height = 0;
  bool quiet = false;
  TrackOptions options;
};

void run_track(const TrackArgs& a) {
  namespace fs = std::filesystem;
  validate(a.options);
  if (static_cast<long long>(a.width) * a.height > kMaxTrailPixels)
    throw CLI::ValidationError(
        "--width/--height",
        fmt::format("{} x {} px is {:.0f} Mpx; the star-trail picture is limited to {} Mpx "
                    "({} MiB of RGB)",
                    a.width, a.height, a.width * double(a.height) / (1 << 20),
                    kMaxTrailPixels >> 20, 3 * (kMaxTrailPixels >> 20)));
  std::vector<fs::path> frames;
  if (!a.images.empty()) frames = list_image_files(a.images);  // fail before any output
  // Both outputs checked and staged before the work, committed together at the end.
  OutputPlan plan;
  plan.add_input(a.points);
  plan.add_input(a.images);
  for (const auto& f : frames) plan.add_input(f);
  const fs::path out_path = plan.add_file("--out", a.out, /*allow_stdout=*/true);
  fs::path trail_path;
  if (!a.trail.empty()) trail_path = plan.add_file("--trail", a.trail);
  std::vector<StarPoint> points = read_star_points(a.points);
  if (points.empty()) throw Error(fmt::format("{}: no star points (header only)", a.points));
  TrackResult r;
  try {
    r = track_star_points(points, a.options);
  } catch (const Error& e) {
    throw Error(fmt::format("{}: {}", a.points, e.what()));
  }
  for (const auto& w : r.warnings)
    std::fprintf(stderr, "startrail track: warning: %s\n", w.c_str());
  // Render before writing anything, so a failing image leaves no output behind.
  RgbImage trail;
  if (!a.trail.empty()) {
    StarTrailOptions so;
    so.width = a.width;
    so.height = a.height;
    if (!frames.empty()) {
      const Image stack = max_stack(frames);
      so.draw_trajectories = a.overlay;
      trail = render_star_trail(r.trajectories, so, &stack);
    } else {
      trail = render_star_trail(r.trajectories, so);
    }
  }
  write_trajectories(out_path, r.trajectories);
  if (!a.trail.empty()) write_png_rgb(trail_path, trail);
  plan.commit();
  if (a.quiet) return;
  // With --out - the CSV is on stdout: the summary goes to stderr.
  std::FILE* const info = a.out == "-" ? stderr : stdout;
  const TrackStats& s = r.stats;
  std::fprintf(info, "points in:           %zu (%zu frames)\n", s.points_in, s.frames);
  std::fprintf(info, "trajectories out:    %zu (confirmed %zu, too short %zu)\n", s.trajectories,
               s.tracks_confirmed, s.tracks_too_short);
  std::fprintf(info, "mean length:         %.1f points\n", s.mean_length);
  std::fprintf(info, "points assigned:     %zu\n", s.points_assigned);
  std::fprintf(info, "unassigned points:   %zu\n", s.points_unassigned);
  std::fprintf(info, "coasted frames:      %zu\n", s.coasts);
  std::fprintf(info, "motion prior:        affine fit %zu frames, bootstrap vote %zu frames\n",
               s.global_fits, s.global_votes);
  std::fprintf(info, "time:                %.1f ms\n", s.elapsed_s * 1e3);
  std::fprintf(info, "wrote %s%s%s\n", a.out.c_str(), a.trail.empty() ? "" : " and ",
               a.trail.c_str());
}

}  // namespace

void add_track_command(CLI::App& app) {
  auto args = std::make_shared<TrackArgs>();
  auto* cmd = app.add_subcommand(
      "track",
      "Associate star points of consecutive frames into trajectories (one per star): "
      "motion prediction with a whole-field motion prior, gating, optimal one-to-one "
      "assignment, coasting over missed frames; writes trajectories CSV "
      "(trajectory,frame,time_s,x,y,flux,...) and optionally a star-trail PNG.");
  TrackOptions& o = args->options;
  cmd->add_option("points", args->points,
                  "Star points CSV (frame,time_s,x,y[,flux,...,hip]), e.g. from 'extract'")
      ->required();
  cmd->add_option("--out,-o", args->out, "Trajectories CSV to write (- = standard output)")
      ->required();
  cmd->add_option("--trail", args->trail,
                  "Star-trail PNG to write: max over the frames of --images, else the "
                  "trajectories as coloured polylines on black");
  cmd->add_option("--images", args->images,
                  "Folder of the frames (FITS/PNG/TIFF/JPEG/PNM) for the star-trail picture");
  cmd->add_flag("--overlay", args->overlay,
                "With --images: draw the trajectories over the max-stack too");
  cmd->add_option("--width", args->width,
                  "Star-trail picture width, px (0: the frames' width, else from the points)")
      ->capture_default_str()
      ->check(whole_in_range(0, kMaxTrailSide, "px"));
  cmd->add_option("--height", args->height,
                  "Star-trail picture height, px (0: the frames' height, else from the points)")
      ->capture_default_str()
      ->check(whole_in_range(0, kMaxTrailSide, "px"));
  cmd->add_option("--min-length", o.min_length, "Shortest trajectory written, points")
      ->capture_default_str()
      ->check(whole_in_range(1, 1000000, "points"));
  cmd->add_option("--gate", o.gate_px,
                  "Gate radius one frame ahead for tracks with >= 2 points, px")
      ->capture_default_str()
      ->check(above(0, 10000, "px"));
  cmd->add_option("--gate-sigmas", o.gate_sigmas,
                  "The gate also covers this many sigma of the prediction uncertainty")
      ->capture_default_str()
      ->check(in_range(0, 100));
  cmd->add_option("--gate-growth", o.gate_growth_px, "Gate growth per missed frame, px")
      ->capture_default_str()
      ->check(in_range(0, 10000, "px"));
  cmd->add_option("--new-gate", o.new_track_gate_px,
                  "Gate radius for a track with a single point, px")
      ->capture_default_str()
      ->check(above(0, 10000, "px"));
  cmd->add_option("--max-gate", o.max_gate_px, "Largest gate radius, px")
      ->capture_default_str()
      ->check(above(0, 10000, "px"));
  cmd->add_option("--noise", o.noise_floor_px, "Smallest centroid noise assumed, px per axis")
      ->capture_default_str()
      ->check(above(0, 100, "px"));
  cmd->add_option("--window", o.motion_window, "Points of a track used for its motion fit")
      ->capture_default_str()
      ->check(whole_in_range(2, 1000, "points"));
  cmd->add_flag(
         "--acceleration",
         [&o](std::int64_t) { o.motion_model = MotionModel::kConstantAcceleration; },
         "Constant-acceleration (quadratic) track model instead of constant velocity")
      ->default_str("off");
  cmd->add_option("--confirm", o.confirm_hits, "Points that confirm a tentative track (M)")
      ->capture_default_str()
      ->check(whole_in_range(1, 1000, "points"));
  cmd->add_option("--max-coast", o.max_coast,
                  "Frames a confirmed track may miss in a row before it ends (K)")
      ->capture_default_str()
      ->check(whole_in_range(0, 1000, "frames"));
  cmd->add_option("--tentative-coast", o.max_tentative_coast,
                  "Frames a tentative track may miss in a row before it is dropped")
      ->capture_default_str()
      ->check(whole_in_range(0, 1000, "frames"));
  cmd->add_flag(
         "--no-global-motion", [&o](std::int64_t) { o.use_global_motion = false; },
         "Do not predict new tracks with the whole-field motion")
      ->default_str("off");
  cmd->add_option("--max-step", o.max_step_px,
                  "Largest frame-to-frame motion the bootstrap vote considers, px")
      ->capture_default_str()
      ->check(above(0, 100000, "px"));
  cmd->add_flag("--quiet,-q", args->quiet, "Print nothing but warnings");
  cmd->callback([args] { run_track(*args); });
}

}  // namespace startrail::cli
