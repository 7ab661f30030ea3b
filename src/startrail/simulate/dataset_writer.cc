#include "startrail/simulate/dataset_writer.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <fstream>

#include "startrail/core/atomic_output.h"
#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/core/parallel.h"
#include "startrail/geometry/rotation.h"
#include "startrail/image/image_io.h"
#include "startrail/simulate/star_points.h"

namespace startrail {
namespace {

std::string num(double v) { return format_number(v); }

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
  f.close();
  if (!f) throw Error(fmt::format("{}: write failed", path.string()));
}

}  // namespace

DatasetSummary write_dataset(const FrameRenderer& renderer, const std::filesystem::path& out_dir,
                             const DatasetOptions& options) {
  const auto t_begin = std::chrono::steady_clock::now();
  const ScenarioConfig& c = renderer.config();
  AtomicDirectory dir(out_dir);
  save_scenario(dir.file("scenario.json"), c);

  std::string frames_csv =
      "# startrail simulated truth per frame; time_s: seconds after start_utc (mid-exposure, "
      "row 0), UTC; q: Hamilton scalar-first inertial->sensor; w: sensor-frame angular "
      "velocity, rad/s\n"
      "frame,time_s,date_utc,q0,q1,q2,q3,wx,wy,wz,boresight_ra_deg,boresight_dec_deg,stars,"
      "substeps,max_smear_px,background_e,noise_sigma_adu\n";
  std::string stars_csv =
      "# startrail simulated truth per star; pixels: x right, y down, centre of the top-left "
      "pixel = (0,0); mid: at the frame time; avg: exposure average; photons: expected "
      "electrons\n"
      "frame,hip,vmag,x_mid,y_mid,x_avg,y_avg,photons,peak_e,smear_px,smear_angle_deg,"
      "row_delay_s\n";
  std::vector<StarPoint> pts_true, pts_noisy;

  DatasetSummary sum;
  sum.frames = c.imaging.frames;
  sum.stars_min = std::numeric_limits<int>::max();
  std::size_t smear_n = 0;
  const int n = c.imaging.frames;
  // Render a batch of frames in parallel, then write them in order from this thread. Memory
  // is bounded: at most 16 frames and at most 512 MiB of float pixels in flight.
  const double frame_bytes = 4.0 * c.camera.width * c.camera.height;
  const int batch = static_cast<int>(std::clamp(512.0 * (1 << 20) / frame_bytes, 1.0, 16.0));
  for (int b0 = 0; b0 < n; b0 += batch) {
    const int bn = std::min(batch, n - b0);
    std::vector<Image> images(static_cast<std::size_t>(bn));
    std::vector<FrameTruth> fts(static_cast<std::size_t>(bn));
    std::vector<std::vector<StarTruth>> sts(static_cast<std::size_t>(bn));
    parallel_for(
        static_cast<std::size_t>(bn),
        [&](std::size_t i) {
          const int f = b0 + static_cast<int>(i);
          if (options.points_only)
            fts[i] = renderer.frame_truth(f, &sts[i]);
          else
            images[i] = renderer.render(f, &sts[i], &fts[i]);
        },
        options.threads);
    for (int i = 0; i < bn; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      const FrameTruth& ft = fts[ui];
      const int f = b0 + i;
      if (!options.points_only) {
        write_fits_u16(dir.file(fmt::format("frame_{:06d}.fits", f)), images[ui]);
        if (options.png) write_png(dir.file(fmt::format("frame_{:06d}.png", f)), images[ui], 16);
      }
      double ra = 0, dec = 0;
      unit_to_radec(ft.boresight_inertial, ra, dec);
      const Eigen::Quaterniond& q = ft.attitude;
      frames_csv += fmt::format(
          "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", f, num(ft.time_s), ft.date_utc,
          num(q.w()), num(q.x()), num(q.y()), num(q.z()), num(ft.omega_sensor.x()),
          num(ft.omega_sensor.y()), num(ft.omega_sensor.z()), num(ra), num(dec), ft.stars,
          ft.substeps, num(ft.max_smear_px), num(ft.background_e), num(ft.noise_sigma_adu));
      for (const StarTruth& st : sts[ui]) {
        stars_csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", st.frame, st.hip,
                                 num(st.vmag), num(st.x_mid), num(st.y_mid), num(st.x_avg),
                                 num(st.y_avg), num(st.photons), num(st.peak_e), num(st.smear_px),
                                 num(st.smear_angle * kRadToDeg), num(st.row_delay_s));
        sum.smear_px_mean += st.smear_px;
        sum.smear_px_max = std::max(sum.smear_px_max, st.smear_px);
        ++smear_n;
      }
      if (options.points_only) {
        FramePoints fp = simulate_points(renderer, ft, sts[ui]);
        pts_true.insert(pts_true.end(), fp.truth.begin(), fp.truth.end());
        pts_noisy.insert(pts_noisy.end(), fp.noisy.begin(), fp.noisy.end());
      }
      sum.stars_mean += ft.stars;
      sum.stars_min = std::min(sum.stars_min, ft.stars);
      sum.stars_max = std::max(sum.stars_max, ft.stars);
      sum.rate_deg_s_mean += ft.omega_sensor.norm() * kRadToDeg;
      sum.noise_sigma_adu_mean += ft.noise_sigma_adu;
      if (options.progress) options.progress(f + 1);
    }
  }
  write_text(dir.file("truth_frames.csv"), frames_csv);
  write_text(dir.file("truth_stars.csv"), stars_csv);
  if (options.points_only) {
    write_star_points(dir.file("points_true.csv"), pts_true);
    write_star_points(dir.file("points.csv"), pts_noisy);
  }
  dir.commit();
  sum.stars_mean /= n;
  sum.rate_deg_s_mean /= n;
  sum.noise_sigma_adu_mean /= n;
  if (smear_n) sum.smear_px_mean /= static_cast<double>(smear_n);
  sum.points_true = pts_true.size();
  sum.points_noisy = pts_noisy.size();
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_begin).count();
  return sum;
}

}  // namespace startrail
