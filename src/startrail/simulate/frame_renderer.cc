#include "startrail/simulate/frame_renderer.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/geometry/time.h"
#include "startrail/simulate/aberration.h"
#include "startrail/simulate/fast_random.h"
#include "startrail/simulate/noise.h"
#include "startrail/simulate/psf_render.h"

namespace startrail {
namespace {

constexpr int kCoarseSamples = 17;
// 3-point Gauss–Legendre nodes on [−½, ½] and weights summing to 1.
constexpr double kGlNode = 0.3872983346207417;  // ½·√(3/5)
constexpr double kGlWeights[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};

double sky_electrons_per_pixel_s(const ScenarioConfig& c) {
  const double pix_arcsec = c.camera.pixel_scale_arcsec();
  const double mag_per_pixel = c.sensor.sky_mag_arcsec2 - 2.5 * std::log10(pix_arcsec * pix_arcsec);
  return c.photometry.electrons_per_second(mag_per_pixel);
}

// ISO 8601 UTC (milliseconds) of `seconds` after `start`, rounded once to the millisecond
// (format_iso8601 on a Julian date can print "…:59:60.000" for a time just below a minute).
std::string utc_after(const UtcTime& start, double seconds) {
  UtcTime midnight = start;
  midnight.hour = midnight.minute = 0;
  midnight.second = 0;
  const double day_jd = julian_date_from_utc(midnight);
  auto ms = static_cast<long long>(
      std::llround((start.hour * 3600.0 + start.minute * 60.0 + start.second + seconds) * 1000.0));
  long long day = ms / 86400000;
  ms -= day * 86400000;
  if (ms < 0) {
    ms += 86400000;
    --day;
  }
  const UtcTime d = utc_from_julian_date(day_jd + static_cast<double>(day) + 0.5);  // noon
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}.{:03d}Z", d.year, d.month, d.day,
                     ms / 3600000, ms / 60000 % 60, ms / 1000 % 60, ms % 1000);
}

ScenarioConfig validated(ScenarioConfig c) {
  c.validate();
  return c;
}

}  // namespace

FrameRenderer::FrameRenderer(ScenarioConfig config, StarCatalog catalog)
    : config_(validated(std::move(config))),
      catalog_(std::move(catalog)),
      profile_(config_.attitude, KeplerOrbit(config_.orbit, config_.orbit_options),
               config_.start_jd()) {
  start_jd_ = config_.start_jd();
  start_utc_ = parse_iso8601(config_.start_utc);
  background_e_ = (config_.sensor.dark_current_e_s + sky_electrons_per_pixel_s(config_)) *
                  config_.imaging.exposure_s;
}

FrameRenderer FrameRenderer::create(const ScenarioConfig& config) {
  config.validate();
  CatalogOptions opt;
  opt.dir = config.catalog_dir;
  opt.max_vmag = config.imaging.mag_limit;
  opt.epoch_jyear = config.catalog_epoch_jyear();
  return FrameRenderer(config, StarCatalog::load(opt));
}

FrameTruth FrameRenderer::frame_truth(int frame, std::vector<StarTruth>* stars) const {
  if (config_.noise.mode == NoiseMode::kSnr &&
      config_.noise.snr_reference == SnrReference::kImagePower) {
    FrameTruth ft;
    render_signal(frame, stars, &ft);  // the noise level needs the whole signal image
    return ft;
  }
  std::vector<StarTruth> local;
  FrameTruth ft = compute(frame, false, nullptr, stars ? stars : &local);
  ft.noise_sigma_adu = frame_noise_sigma_adu(stars ? *stars : local, nullptr);
  return ft;
}

Image FrameRenderer::render_signal(int frame, std::vector<StarTruth>* stars,
                                   FrameTruth* truth) const {
  Image signal(config_.camera.width, config_.camera.height, 0.0f);
  std::vector<StarTruth> local;
  FrameTruth ft = compute(frame, true, &signal, stars ? stars : &local);
  ft.noise_sigma_adu = frame_noise_sigma_adu(stars ? *stars : local, &signal);
  if (truth) *truth = ft;
  return signal;
}

Image FrameRenderer::render(int frame, std::vector<StarTruth>* stars, FrameTruth* truth) const {
  FrameTruth ft;
  Image img = render_signal(frame, stars, &ft);
  FastRng rng(config_.seed, static_cast<std::uint64_t>(frame));
  apply_sensor_model(img, background_e_, config_.sensor, config_.noise.mode, ft.noise_sigma_adu,
                     rng);
  FrameInfo& info = img.info;
  info.time_s = ft.time_s;
  info.date_obs = ft.date_utc;
  info.exposure_s = config_.imaging.exposure_s;
  info.attitude = ft.attitude;
  info.bit_depth = config_.sensor.bit_depth;
  info.saturation = config_.sensor.saturation_adu();
  info.keywords["FRAME"] = std::to_string(frame);
  info.keywords["SCENARIO"] = config_.name;
  info.keywords["SEED"] = std::to_string(config_.seed);
  info.keywords["NOISEMOD"] = to_string(config_.noise.mode);
  info.keywords["NOISESIG"] = fmt::format("{:.6g}", ft.noise_sigma_adu);
  info.keywords["GAIN"] = fmt::format("{:.6g}", config_.sensor.gain_e_per_adu);
  info.keywords["BIAS"] = fmt::format("{:.6g}", config_.sensor.bias_adu);
  info.keywords["PSFSIGMA"] = fmt::format("{:.6g}", config_.imaging.psf_sigma_px);
  info.keywords["FOCALLEN"] = fmt::format("{:.6g}", config_.camera.focal_length_mm);
  info.keywords["PIXPITCH"] = fmt::format("{:.6g}", config_.camera.pixel_pitch_mm);
  info.keywords["LINETIME"] = fmt::format("{:.6g}", config_.imaging.line_time_s);
  if (truth) *truth = ft;
  return img;
}

double FrameRenderer::frame_noise_sigma_adu(const std::vector<StarTruth>& stars,
                                            const Image* signal) const {
  const SensorOptions& s = config_.sensor;
  const double g = s.gain_e_per_adu;
  if (config_.noise.mode == NoiseMode::kPhysical)
    return std::sqrt(background_e_ + s.read_noise_e * s.read_noise_e) / g;
  if (config_.noise.mode == NoiseMode::kNone) return 0.0;
  const double headroom = std::max(0.0, s.full_well_e - background_e_);
  if (config_.noise.snr_reference == SnrReference::kImagePower) {
    if (!signal) throw Error("internal: image_power SNR needs the signal image");
    double p = 0;
    for (float v : signal->data) {
      const double a = std::min<double>(v, headroom) / g;
      p += a * a;
    }
    p /= static_cast<double>(signal->data.size());
    return snr_sigma_from_power(p, config_.noise.snr_db);
  }
  double amplitude = 0;
  if (!stars.empty()) {
    for (const StarTruth& st : stars) amplitude += std::min(st.peak_e, headroom);
    amplitude /= static_cast<double>(stars.size());
  } else {
    const double f = std::erf(0.5 / (std::sqrt(2.0) * config_.imaging.psf_sigma_px));
    amplitude =
        std::min(headroom, config_.photometry.electrons_per_second(config_.imaging.mag_limit) *
                               config_.imaging.exposure_s * f * f);
  }
  return snr_sigma_from_amplitude(amplitude / g, config_.noise.snr_db);
}

FrameTruth FrameRenderer::compute(int frame, bool with_signal, Image* signal,
                                  std::vector<StarTruth>* stars) const {
  if (frame < 0) throw Error(fmt::format("frame index must be ≥ 0, got {}", frame));
  const ImagingOptions& im = config_.imaging;
  const CameraModel& cam = config_.camera;
  const int W = cam.width, H = cam.height;
  const double t = config_.frame_time_s(frame);
  const double T = im.exposure_s;
  const double t0 = t - 0.5 * T;
  const double lt = im.line_time_s;
  const bool rolling = lt > 0;

  FrameTruth ft;
  ft.frame = frame;
  ft.time_s = t;
  ft.date_utc = utc_after(start_utc_, t);
  ft.attitude = profile_.sensor_attitude(t);
  ft.omega_sensor = profile_.angular_velocity_sensor(t);
  ft.boresight_inertial = ft.attitude.conjugate() * Eigen::Vector3d::UnitZ();
  ft.background_e = background_e_;

  // Candidates: a cone around the mid-exposure boresight that covers the image corners, the
  // motion over the exposure (and rolling-shutter readout) and the PSF box.
  const double pix_rad = cam.pixel_scale_arcsec() * kArcsecToRad;
  const double rate = ft.omega_sensor.norm();
  const double radius = cam.fov_radius_deg() * kDegToRad + 2.0 * rate * (T + H * lt) +
                        (im.psf_box_sigmas * im.psf_sigma_px + 3.0) * pix_rad + 40.0 * kArcsecToRad;
  std::vector<std::size_t> idx;
  catalog_.cone_search(ft.boresight_inertial, radius, im.mag_limit, idx);

  Eigen::Vector3d v_obs = Eigen::Vector3d::Zero();
  if (im.aberration)
    v_obs = observer_velocity_km_s(start_jd_ + t / kSecondsPerDay,
                                   profile_.orbit_state(t).velocity_km_s);

  // Attitude as rotation matrices at arbitrary times; cached grids for the global shutter.
  auto rot = [&](double time) { return profile_.sensor_attitude(time).toRotationMatrix(); };
  const double margin = im.psf_box_sigmas * im.psf_sigma_px + 2.0;
  auto far_outside = [&](const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
    return hi.x() < -margin || hi.y() < -margin || lo.x() > W - 1 + margin ||
           lo.y() > H - 1 + margin;
  };

  struct Candidate {
    std::size_t index;
    Eigen::Vector3d u;  // apparent direction, inertial
    double delay = 0;   // rolling-shutter delay, s
  };
  std::vector<Candidate> cands;
  cands.reserve(idx.size());
  std::vector<Eigen::Matrix3d> coarse(kCoarseSamples);
  for (int i = 0; i < kCoarseSamples; ++i) coarse[i] = rot(t0 + T * i / (kCoarseSamples - 1));
  const Eigen::Matrix3d r_mid = ft.attitude.toRotationMatrix();
  double max_len = 0;
  for (std::size_t i : idx) {
    Candidate cd{i, catalog_[i].unit.normalized()};
    if (im.aberration) cd.u = aberrate(cd.u, v_obs);
    if (rolling) {
      auto p = cam.project_to_pixel(r_mid * cd.u);
      if (!p) continue;
      for (int it = 0; it < 2; ++it) {
        cd.delay = std::clamp(p->y(), 0.0, H - 1.0) * lt;
        p = cam.project_to_pixel(rot(t + cd.delay) * cd.u);
        if (!p) break;
      }
      if (!p) continue;
      cd.delay = std::clamp(p->y(), 0.0, H - 1.0) * lt;
    }
    double len = 0;
    Eigen::Vector2d prev, lo, hi;
    bool ok = true;
    for (int k = 0; k < kCoarseSamples && ok; ++k) {
      const Eigen::Matrix3d r =
          rolling ? rot(t0 + cd.delay + T * k / (kCoarseSamples - 1)) : coarse[k];
      auto p = cam.project_to_pixel(r * cd.u);
      if (!p) {
        ok = false;
        break;
      }
      if (k == 0) {
        lo = hi = *p;
      } else {
        len += (*p - prev).norm();
        lo = lo.cwiseMin(*p);
        hi = hi.cwiseMax(*p);
      }
      prev = *p;
    }
    if (!ok || far_outside(lo, hi)) continue;
    max_len = std::max(max_len, len);
    cands.push_back(cd);
  }
  const int K =
      std::clamp(static_cast<int>(std::ceil(max_len / im.max_substep_px)), 1, im.max_substeps);
  ft.substeps = K;
  const double dt = T / K;
  std::vector<Eigen::Matrix3d> sub, gl;
  if (!rolling) {
    sub.resize(K);
    gl.resize(3 * static_cast<std::size_t>(K));
    for (int k = 0; k < K; ++k) {
      const double tc = t0 + (k + 0.5) * dt;
      sub[k] = rot(tc);
      gl[3 * k] = rot(tc - kGlNode * dt);
      gl[3 * k + 1] = sub[k];
      gl[3 * k + 2] = rot(tc + kGlNode * dt);
    }
  }

  PsfRenderOptions psf;
  psf.sigma_px = im.psf_sigma_px;
  psf.box_sigmas = im.psf_box_sigmas;
  stars->clear();
  std::vector<Eigen::Vector2d> path(static_cast<std::size_t>(K));
  for (const Candidate& cd : cands) {
    const CatalogStar& cs = catalog_[cd.index];
    Eigen::Vector2d avg = Eigen::Vector2d::Zero();
    bool ok = true;
    for (int k = 0; k < K && ok; ++k) {
      const double tc = t0 + cd.delay + (k + 0.5) * dt;
      const Eigen::Vector3d v =
          rolling ? Eigen::Vector3d(rot(tc) * cd.u) : Eigen::Vector3d(sub[k] * cd.u);
      auto p = cam.project_to_pixel(v);
      if (!p) {
        ok = false;
        break;
      }
      path[static_cast<std::size_t>(k)] = *p;
      for (int g = 0; g < 3; ++g) {
        Eigen::Vector2d q;
        if (g == 1) {
          q = *p;
        } else {
          const Eigen::Matrix3d r = rolling ? rot(tc + (g - 1) * kGlNode * dt) : gl[3 * k + g];
          auto pg = cam.project_to_pixel(r * cd.u);
          if (!pg) {
            ok = false;
            break;
          }
          q = *pg;
        }
        avg += kGlWeights[g] * q;
      }
    }
    if (!ok) continue;
    avg /= K;
    StarTruth st;
    st.frame = frame;
    st.hip = cs.hip;
    st.vmag = cs.vmag;
    st.x_avg = avg.x();
    st.y_avg = avg.y();
    st.photons = config_.photometry.electrons_per_second(cs.vmag) * T;
    st.row_delay_s = cd.delay;
    auto pm = cam.project_to_pixel(r_mid * cd.u);
    auto ps = cam.project_to_pixel(rot(t0 + cd.delay) * cd.u);
    auto pe = cam.project_to_pixel(rot(t0 + cd.delay + T) * cd.u);
    if (!pm || !ps || !pe) continue;
    st.x_mid = pm->x();
    st.y_mid = pm->y();
    st.smear_px = (*pe - *ps).norm();
    st.smear_angle = std::atan2(pe->y() - ps->y(), pe->x() - ps->x());
    const StarStamp stamp = render_star_stamp(path, st.photons, psf, W, H);
    st.peak_e = stamp.peak;
    if (with_signal && signal) add_stamp(*signal, stamp);
    if (cam.in_image(avg, 0)) {
      stars->push_back(st);
      ft.max_smear_px = std::max(ft.max_smear_px, st.smear_px);
    }
  }
  ft.stars = static_cast<int>(stars->size());
  return ft;
}

Image render_frame(const ScenarioConfig& config, const StarCatalog& catalog, int frame,
                   std::vector<StarTruth>* truth) {
  FrameRenderer r(config, catalog);
  return r.render(frame, truth);
}

}  // namespace startrail
