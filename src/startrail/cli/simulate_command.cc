// `startrail simulate`: the star sensor imaging simulator (frames + truth, or star points).
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "startrail/cli/commands.h"
#include "startrail/cli/option_checks.h"
#include "startrail/core/error.h"
#include "startrail/core/output_plan.h"
#include "startrail/core/progress.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"
#include "startrail/simulate/dataset_writer.h"
#include "startrail/simulate/frame_renderer.h"
#include "startrail/simulate/scenario.h"

namespace startrail::cli {
namespace {

struct SimulateArgs {
  std::string preset = "paper";
  std::string config;
  std::string out;
  int frames = 0;
  std::uint64_t seed = 1;
  bool png = false;
  bool points_only = false;
  unsigned threads = 0;
  double exposure_s = 0, frame_rate_hz = 0, snr_db = 0, mag_limit = 0, slew_rate_deg_s = 0;
  std::vector<double> slew_axis = {1, 0, 0};
  double psf_sigma_px = 0, line_time_s = 0, centroid_sigma_px = 0, min_peak_snr = 0;
  std::string noise, start, catalog_dir;
  bool no_aberration = false;
  bool print_config = false;
  bool quiet = false;
  bool force = false;
};

std::string preset_list() {
  std::string s;
  for (const auto& n : preset_names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  auto* cmd = app.add_subcommand(
      "simulate",
      "Simulate a star sensor's dynamic imaging: smeared star frames (16-bit FITS) from the "
      "star catalog, an orbit and an attitude profile, with truth tables (or star points "
      "only). Pixels: x right, y down, (0,0) = centre of the top-left pixel; quaternions "
      "Hamilton scalar-first inertial->sensor.");
  auto* o_preset = cmd->add_option("--preset", args->preset, "Scenario preset: " + preset_list())
                       ->capture_default_str();
  auto* o_config = cmd->add_option("--config", args->config,
                                   "Scenario JSON (startrail.scenario v1, e.g. a previous "
                                   "run's scenario.json) instead of a preset");
  o_config->excludes(o_preset);
  cmd->add_option("--out", args->out,
                  "Output folder, replaced as a whole at the end; an existing folder only if "
                  "it is empty or startrail wrote it (else --force)");
  cmd->add_flag("--force", args->force,
                "Let --out replace an existing non-empty folder that startrail did not write "
                "(its files are deleted)");
  auto* o_frames = cmd->add_option("--frames", args->frames,
                                   "Number of frames (default: the "
                                   "scenario's, paper: 300)")
                       ->check(whole_in_range(1, 10000000, "frames"));
  auto* o_seed = cmd->add_option("--seed", args->seed, "Random seed for noise and jitter")
                     ->capture_default_str();
  cmd->add_flag("--png", args->png, "Also write 16-bit PNG copies of the frames");
  cmd->add_flag("--points-only", args->points_only,
                "Write truth and star points (points_true.csv, points.csv) without rendering");
  cmd->add_option("--threads", args->threads, "Rendering threads, 0 = all cores")
      ->capture_default_str()
      ->check(whole_in_range(0, 1024));
  auto* o_exp = cmd->add_option("--exposure", args->exposure_s, "Exposure time, s (paper: 0.1)")
                    ->check(above(0, 3600, "s"));
  auto* o_rate = cmd->add_option("--frame-rate", args->frame_rate_hz, "Frame rate, Hz (paper: 1)")
                     ->check(above(0, 10000, "Hz"));
  auto* o_snr = cmd->add_option(
                       "--snr-db", args->snr_db,
                       "White-noise SNR, dB, by the scenario's snr_reference (paper: image_power, "
                       "10 log10 of mean squared star signal / sigma^2; paper-flat: mean_peak, "
                       "20 log10(mean star peak / sigma)); sets the noise mode to snr (paper: 5)")
                    ->check(in_range(kMinSnrDb, kMaxSnrDb, "dB"));
  auto* o_noise = cmd->add_option("--noise", args->noise, "Noise mode: none, physical, snr")
                      ->check(CLI::IsMember({"none", "physical", "snr"}));
  auto* o_mag =
      cmd->add_option("--mag-limit", args->mag_limit, "Faintest magnitude rendered, V (paper: 6)")
          ->check(in_range(kMinMagLimit, kMaxMagLimit, "mag"));
  auto* o_slew = cmd->add_option("--slew-rate", args->slew_rate_deg_s,
                                 "Extra constant slew, deg/s, about --slew-axis (body axes), "
                                 "on top of the Earth-pointing motion")
                     ->check(in_range(-kMaxSlewRateDegS, kMaxSlewRateDegS, "deg/s"));
  cmd->add_option("--slew-axis", args->slew_axis,
                  "Slew axis in body axes (x along-track, y = -orbit normal, z nadir)")
      ->expected(3)
      ->capture_default_str()
      ->check(in_range(-1e6, 1e6));
  auto* o_psf =
      cmd->add_option("--psf-sigma", args->psf_sigma_px, "Gaussian PSF sigma, px (paper: 1)")
          ->check(in_range(kMinPsfSigmaPx, kMaxPsfSigmaPx, "px"));
  auto* o_line = cmd->add_option("--line-time", args->line_time_s,
                                 "Rolling-shutter line time, s (0 = global shutter; all "
                                 "lines must be read within one frame period)")
                     ->check(in_range(0, 1e-3, "s"));
  auto* o_cs = cmd->add_option("--centroid-sigma", args->centroid_sigma_px,
                               "--points-only: fixed centroid noise per axis, px "
                               "(default: Cramer-Rao-like formula)")
                   ->check(in_range(0, 10, "px"));
  auto* o_minsnr = cmd->add_option("--min-peak-snr", args->min_peak_snr,
                                   "--points-only: keep a noisy point only if its peak / "
                                   "background sigma >= this (default 5)")
                       ->check(in_range(0, 1000));
  auto* o_start = cmd->add_option("--start", args->start,
                                  "Start time of frame 0, ISO 8601 UTC (orbit elements keep "
                                  "their epoch)");
  auto* o_cat = cmd->add_option("--catalog-dir", args->catalog_dir,
                                "Stellarium star catalog folder (default: "
                                "$STARTRAIL_CATALOG_DIR or /usr/share/stellarium/stars/default)");
  cmd->add_flag("--no-aberration", args->no_aberration, "Do not apply stellar aberration");
  cmd->add_flag("--print-config", args->print_config,
                "Print the resulting scenario JSON and exit (nothing is written)");
  cmd->add_flag("--quiet", args->quiet, "No summary output");

  cmd->callback([=] {
    const SimulateArgs& a = *args;
    ScenarioConfig c = a.config.empty() ? scenario_preset(a.preset) : load_scenario(a.config);
    if (o_seed->count()) {
      c.seed = a.seed;
      c.attitude.seed = a.seed;
    }
    if (o_frames->count()) c.imaging.frames = a.frames;
    if (o_exp->count()) c.imaging.exposure_s = a.exposure_s;
    if (o_rate->count()) c.imaging.frame_rate_hz = a.frame_rate_hz;
    if (o_noise->count()) c.noise.mode = noise_mode_from_string(a.noise);
    if (o_snr->count()) {
      c.noise.snr_db = a.snr_db;
      if (!o_noise->count()) c.noise.mode = NoiseMode::kSnr;
    }
    if (o_mag->count()) c.imaging.mag_limit = a.mag_limit;
    if (o_slew->count()) {
      Eigen::Vector3d axis(a.slew_axis[0], a.slew_axis[1], a.slew_axis[2]);
      if (!(axis.norm() > 0) || !axis.allFinite())
        throw Error("--slew-axis: expected a non-zero vector of 3 numbers");
      c.attitude.slew_rate_body = axis.normalized() * a.slew_rate_deg_s * kDegToRad;
    }
    if (o_psf->count()) c.imaging.psf_sigma_px = a.psf_sigma_px;
    if (o_line->count()) c.imaging.line_time_s = a.line_time_s;
    if (o_cs->count()) c.points.centroid_sigma_px = a.centroid_sigma_px;
    if (o_minsnr->count()) c.points.min_peak_snr = a.min_peak_snr;
    if (o_start->count()) {
      try {
        parse_iso8601(a.start);
      } catch (const Error& e) {
        throw CLI::ValidationError("--start", e.what());
      }
      c.start_utc = a.start;
    }
    if (o_cat->count()) c.catalog_dir = a.catalog_dir;
    if (a.no_aberration) c.imaging.aberration = false;
    c.validate();
    if (a.print_config) {
      std::printf("%s\n", scenario_to_json(c).dump(2).c_str());
      return;
    }
    if (a.out.empty()) throw Error("--out: an output folder is required");
    // The output folder is checked and staged before the catalog is read or a frame rendered.
    OutputPlan plan;
    plan.add_input(a.config);
    const char* env_dir = std::getenv(kCatalogDirEnv);
    plan.add_input(!c.catalog_dir.empty()           ? c.catalog_dir
                   : env_dir != nullptr && *env_dir ? std::string(env_dir)
                                                    : std::string(kDefaultStellariumDir));
    const std::filesystem::path out_dir = plan.add_folder("--out", a.out, a.force);
    FrameRenderer renderer = FrameRenderer::create(c);
    DatasetOptions opt;
    opt.png = a.png;
    opt.points_only = a.points_only;
    opt.threads = a.threads;
    ProgressBar bar("simulate", static_cast<std::size_t>(c.imaging.frames),
                    progress_options(!a.quiet));
    opt.progress = [&bar](int done) { bar.set(static_cast<std::size_t>(done)); };
    const DatasetSummary s = write_dataset(renderer, out_dir, opt);
    bar.finish();
    plan.commit();
    if (s.stars_max == 0)
      std::fprintf(stderr,
                   "startrail simulate: warning: no star in any frame (V < %g, smear up to %.0f "
                   "px per exposure): check --mag-limit, --slew-rate and the camera\n",
                   c.imaging.mag_limit, s.smear_px_max);
    if (a.quiet) return;
    const CameraModel& cam = c.camera;
    std::printf(
        "%s",
        fmt::format("simulated '{}' (seed {}): {} frames{} -> {}\n"
                    "  camera {}x{} px, f {} mm, {:.2f}\"/px, field {:.2f} deg; exposure "
                    "{} s at {} Hz; V < {}\n"
                    "  stars per frame: mean {:.1f}, min {}, max {}\n"
                    "  angular rate {:.4f} deg/s; smear per exposure {:.3f} px mean, "
                    "{:.3f} px max\n"
                    "  noise: {}{}; sigma {:.2f} ADU mean\n",
                    c.name, c.seed, s.frames, a.points_only ? " (points only)" : "", a.out,
                    cam.width, cam.height, cam.focal_length_mm, cam.pixel_scale_arcsec(),
                    cam.fov_x_deg(), c.imaging.exposure_s, c.imaging.frame_rate_hz,
                    c.imaging.mag_limit, s.stars_mean, s.stars_min, s.stars_max, s.rate_deg_s_mean,
                    s.smear_px_mean, s.smear_px_max, to_string(c.noise.mode),
                    c.noise.mode == NoiseMode::kSnr ? fmt::format(" at {} dB ({})", c.noise.snr_db,
                                                                  to_string(c.noise.snr_reference))
                                                    : std::string(),
                    s.noise_sigma_adu_mean)
            .c_str());
    if (a.points_only)
      std::printf("  points: %zu true, %zu noisy (detectable)\n", s.points_true, s.points_noisy);
    std::printf("  time %.2f s (%.1f ms per frame)\n", s.seconds, 1000.0 * s.seconds / s.frames);
  });
}

}  // namespace startrail::cli
