// The imaging simulator against geometry and physics with known answers.
#include "startrail/simulate/frame_renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"
#include "startrail/simulate/aberration.h"

namespace startrail {
namespace {

constexpr double kRa = 123.4, kDec = -35.6;

// Inertial pointing at (kRa, kDec), sensor = body, no aberration, no noise.
ScenarioConfig inertial_config() {
  ScenarioConfig c = scenario_preset("paper-flat");  // snr_reference mean_peak
  c.attitude.pointing = AttitudeProfileOptions::Pointing::kInertial;
  c.attitude.inertial_attitude = attitude_from_pointing(kRa, kDec, 30.0);
  c.attitude.body_to_sensor = Eigen::Quaterniond::Identity();
  c.imaging.aberration = false;
  c.noise.mode = NoiseMode::kNone;
  c.imaging.frames = 10;
  return c;
}

CatalogStar star(long long hip, const Eigen::Vector3d& u, double vmag) {
  CatalogStar s;
  s.hip = hip;
  unit_to_radec(u, s.ra_deg, s.dec_deg);
  s.vmag = vmag;
  s.epoch_jyear = 2000.0;
  return s;
}

// A star whose (undistorted) image would be at pixel (x, y) for the mid attitude q.
CatalogStar star_at(long long hip, const ScenarioConfig& c, double x, double y, double vmag) {
  const Eigen::Vector3d v = c.camera.pixel_to_direction({x, y});
  const Eigen::Quaterniond q = c.attitude.inertial_attitude;  // sensor = body
  return star(hip, q.conjugate() * v, vmag);
}

const StarTruth* find(const std::vector<StarTruth>& v, long long hip) {
  for (const auto& s : v)
    if (s.hip == hip) return &s;
  return nullptr;
}

TEST(FrameRenderer, BoresightStarLandsOnThePrincipalPoint) {
  for (double cx : {std::numeric_limits<double>::quiet_NaN(), 500.25}) {
    ScenarioConfig c = inertial_config();
    c.camera.cx = cx;
    c.camera.cy = std::isnan(cx) ? cx : 530.75;
    c.camera.k1 = -0.02;  // distortion is zero on the axis
    StarCatalog cat = StarCatalog::from_stars({star(7, radec_to_unit(kRa, kDec), 3.0)});
    FrameRenderer r(c, cat);
    std::vector<StarTruth> st;
    r.frame_truth(3, &st);
    ASSERT_EQ(st.size(), 1u);
    EXPECT_NEAR(st[0].x_mid, c.camera.principal_x(), 1e-7);
    EXPECT_NEAR(st[0].y_mid, c.camera.principal_y(), 1e-7);
    EXPECT_NEAR(st[0].x_avg, c.camera.principal_x(), 1e-7);
    EXPECT_NEAR(st[0].smear_px, 0.0, 1e-7);
  }
}

TEST(FrameRenderer, AnglesBetweenStarsArePreservedThroughProjectionAndBack) {
  ScenarioConfig c = inertial_config();
  c.camera.k1 = -0.05;
  c.camera.k2 = 0.01;
  c.camera.p1 = 2e-4;
  c.camera.p2 = -1e-4;
  const Eigen::Quaterniond q = c.attitude.inertial_attitude;
  std::vector<CatalogStar> stars;
  const double offsets[][2] = {
      {0.0, 0.0}, {0.12, -0.05}, {-0.15, 0.1}, {0.05, 0.16}, {-0.1, -0.14}};
  for (int i = 0; i < 5; ++i)
    stars.push_back(star(
        i + 1, q.conjugate() * Eigen::Vector3d(offsets[i][0], offsets[i][1], 1).normalized(), 4.0));
  FrameRenderer r(c, StarCatalog::from_stars(stars));
  std::vector<StarTruth> st;
  r.frame_truth(0, &st);
  ASSERT_EQ(st.size(), 5u);
  for (std::size_t i = 0; i < st.size(); ++i)
    for (std::size_t j = i + 1; j < st.size(); ++j) {
      const Eigen::Vector3d a = c.camera.pixel_to_direction({st[i].x_mid, st[i].y_mid});
      const Eigen::Vector3d b = c.camera.pixel_to_direction({st[j].x_mid, st[j].y_mid});
      const CatalogStar& si = stars[static_cast<std::size_t>(st[i].hip - 1)];
      const CatalogStar& sj = stars[static_cast<std::size_t>(st[j].hip - 1)];
      const double sky =
          angle_between(radec_to_unit(si.ra_deg, si.dec_deg), radec_to_unit(sj.ra_deg, sj.dec_deg));
      EXPECT_NEAR(angle_between(a, b) * kRadToArcsec, sky * kRadToArcsec, 1e-4);
    }
}

TEST(FrameRenderer, SmearLengthIsRateTimesExposureOverPixelScale) {
  ScenarioConfig c = inertial_config();
  const double rate = 1.0 * kDegToRad;  // 1°/s about sensor x, perpendicular to the boresight
  c.attitude.slew_rate_body = Eigen::Vector3d(rate, 0, 0);
  c.imaging.exposure_s = 0.2;
  StarCatalog cat = StarCatalog::from_stars({star(1, radec_to_unit(kRa, kDec), 3.0)});
  FrameRenderer r(c, cat);
  std::vector<StarTruth> st;
  const FrameTruth ft = r.frame_truth(0, &st);
  ASSERT_EQ(st.size(), 1u);
  const double f = c.camera.focal_px();
  // The star crosses the boresight at mid-exposure: y = ±f·tan(ωT/2) at the ends.
  EXPECT_NEAR(st[0].smear_px, 2 * f * std::tan(rate * 0.1), 1e-6);
  const double simple = rate * 0.2 * kRadToArcsec / c.camera.pixel_scale_arcsec();
  EXPECT_NEAR(st[0].smear_px, simple, 1e-4 * simple);              // ≈ 10.1 px
  EXPECT_NEAR(std::fabs(std::cos(st[0].smear_angle)), 0.0, 1e-6);  // along image y
  EXPECT_NEAR(ft.omega_sensor.x(), rate, 1e-12);
  EXPECT_LE(st[0].smear_px / ft.substeps, c.imaging.max_substep_px * 1.01);
}

// Intensity centroid in a box around (x, y), background `bg` subtracted.
Eigen::Vector2d centroid(const Image& img, double x, double y, int half, double bg = 0) {
  double s = 0, sx = 0, sy = 0;
  for (int j = std::max(0, int(y) - half); j <= std::min(img.height - 1, int(y) + half); ++j)
    for (int i = std::max(0, int(x) - half); i <= std::min(img.width - 1, int(x) + half); ++i) {
      const double v = img.at(i, j) - bg;
      s += v;
      sx += v * i;
      sy += v * j;
    }
  return {sx / s, sy / s};
}

TEST(FrameRenderer, NoiseFreeCentroidIsTheExposureAveragedPositionOnACurvedPath) {
  ScenarioConfig c = inertial_config();
  // 4°/s about an axis 27° from the boresight: off-axis stars move on curved arcs.
  c.attitude.slew_rate_body = Eigen::Vector3d(1, 0.5, 2).normalized() * 4.0 * kDegToRad;
  c.imaging.exposure_s = 0.2;
  std::vector<CatalogStar> stars = {star_at(1, c, 200, 250, 2.0), star_at(2, c, 800, 300, 2.5),
                                    star_at(3, c, 512, 512, 2.0), star_at(4, c, 300, 820, 3.0),
                                    star_at(5, c, 850, 850, 2.2)};
  FrameRenderer r(c, StarCatalog::from_stars(stars));
  std::vector<StarTruth> st;
  FrameTruth ft;
  const Image signal = r.render_signal(0, &st, &ft);
  ASSERT_EQ(st.size(), 5u);
  std::vector<StarTruth> st_adu;
  const Image adu = r.render(0, &st_adu);
  for (const StarTruth& s : st) {
    ASSERT_GT(s.smear_px, 10.0);
    // The path bends: the mean position is off the start–end chord's midpoint.
    const Eigen::Vector2d c1 =
        centroid(signal, s.x_avg, s.y_avg, static_cast<int>(s.smear_px) + 10);
    EXPECT_NEAR(c1.x(), s.x_avg, 0.01) << s.hip;
    EXPECT_NEAR(c1.y(), s.y_avg, 0.01) << s.hip;
    const Eigen::Vector2d c2 =
        centroid(adu, s.x_avg, s.y_avg, static_cast<int>(s.smear_px) + 10,
                 c.sensor.bias_adu + r.background_e() / c.sensor.gain_e_per_adu);
    EXPECT_NEAR(c2.x(), s.x_avg, 0.01) << s.hip;
    EXPECT_NEAR(c2.y(), s.y_avg, 0.01) << s.hip;
    // The dynamic imaging error the simulator exists for: avg ≠ mid by more than the noise.
    EXPECT_GT(std::hypot(s.x_avg - s.x_mid, s.y_avg - s.y_mid), 0.0);
  }
  EXPECT_GE(ft.substeps, static_cast<int>(ft.max_smear_px / 0.2));
}

TEST(FrameRenderer, StarCountEqualsBruteForceProjectionOfTheCatalog) {
  // A random sky of 20000 stars (≈ 20 per frame), the real Earth-pointing attitude.
  ScenarioConfig c = scenario_preset("paper");
  c.imaging.aberration = true;
  std::vector<CatalogStar> stars;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01;
  std::uniform_real_distribution<double> mag(1.0, 6.5);
  for (int i = 0; i < 20000; ++i)
    stars.push_back(
        star(i + 1, Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized(), mag(rng)));
  const StarCatalog cat = StarCatalog::from_stars(stars);
  FrameRenderer r(c, cat);
  for (int frame : {0, 97}) {
    std::vector<StarTruth> st;
    const FrameTruth ft = r.frame_truth(frame, &st);
    const double t = c.frame_time_s(frame);
    const Eigen::Vector3d v = observer_velocity_km_s(r.attitude().julian_date(t),
                                                     r.attitude().orbit_state(t).velocity_km_s);
    std::set<long long> brute, edge;
    for (const CatalogStar& s : cat.stars()) {
      if (!(s.vmag < c.imaging.mag_limit)) continue;
      auto p = c.camera.project_to_pixel(ft.attitude * aberrate(s.unit, v));
      if (!p || !c.camera.in_image(*p, 0)) continue;
      brute.insert(s.hip);
      if (!c.camera.in_image(*p, 1.0)) edge.insert(s.hip);
    }
    std::set<long long> sim;
    for (const auto& s : st) sim.insert(s.hip);
    for (long long h : brute) EXPECT_TRUE(sim.count(h) || edge.count(h)) << h;
    for (long long h : sim) EXPECT_TRUE(brute.count(h) || edge.count(h)) << h;
    EXPECT_GT(sim.size(), 5u);
    // Catalog density: N(V<6)·Ω_image/4π, Ω = 4·asin(sin α sin β) for a gnomonic rectangle.
    const double a = std::atan(512.0 / c.camera.focal_px());
    const double omega = 4 * std::asin(std::sin(a) * std::sin(a));
    std::size_t bright = 0;
    for (const auto& s : cat.stars()) bright += s.vmag < 6.0;
    const double expected = static_cast<double>(bright) * omega / (4 * kPi);
    EXPECT_NEAR(static_cast<double>(sim.size()), expected, 4 * std::sqrt(expected));
  }
}

TEST(FrameRenderer, RollingShutterDelaysEachRow) {
  ScenarioConfig c = inertial_config();
  c.attitude.slew_rate_body = Eigen::Vector3d(0, 2.0 * kDegToRad, 0);  // stars move along x
  std::vector<CatalogStar> stars = {star_at(1, c, 400, 100, 3), star_at(2, c, 600, 900, 3)};
  FrameRenderer global(c, StarCatalog::from_stars(stars));
  c.imaging.line_time_s = 20e-6;
  FrameRenderer rolling(c, StarCatalog::from_stars(stars));
  std::vector<StarTruth> g, rs;
  global.frame_truth(0, &g);
  rolling.frame_truth(0, &rs);
  ASSERT_EQ(g.size(), 2u);
  ASSERT_EQ(rs.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const StarTruth& a = *find(g, i + 1);
    const StarTruth& b = *find(rs, i + 1);
    EXPECT_NEAR(b.row_delay_s, b.y_avg * 20e-6, 1e-7);
    const double speed = a.smear_px / c.imaging.exposure_s;  // px/s
    EXPECT_NEAR(b.x_avg - a.x_avg, speed * std::cos(a.smear_angle) * b.row_delay_s,
                0.01 * speed * b.row_delay_s + 1e-4);
    EXPECT_NEAR(b.x_mid, a.x_mid, 1e-9);  // truth at the frame time is unchanged
  }
}

TEST(FrameRenderer, AberrationShiftsStarsByUpToVOverC) {
  ScenarioConfig c = inertial_config();
  std::vector<CatalogStar> stars = {star_at(1, c, 512, 512, 3), star_at(2, c, 100, 900, 3)};
  FrameRenderer off(c, StarCatalog::from_stars(stars));
  c.imaging.aberration = true;
  FrameRenderer on(c, StarCatalog::from_stars(stars));
  std::vector<StarTruth> a, b;
  off.frame_truth(0, &a);
  on.frame_truth(0, &b);
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  const double max_px =
      (29.8 + 7.6) / kSpeedOfLightKmS * kRadToArcsec / c.camera.pixel_scale_arcsec();
  for (std::size_t i = 0; i < 2; ++i) {
    const double d = std::hypot(b[i].x_mid - a[i].x_mid, b[i].y_mid - a[i].y_mid);
    EXPECT_GT(d, 0.01);
    EXPECT_LT(d, max_px * 1.05);
  }
}

struct NoiseStats {
  double mean = 0, sd = 0;
};
// Pixels farther than `clear` px from every listed star.
NoiseStats background_stats(const Image& img, const std::vector<StarTruth>& st, double clear) {
  double s = 0, s2 = 0;
  double n = 0;
  for (int y = 0; y < img.height; y += 1)
    for (int x = 0; x < img.width; x += 1) {
      bool near = false;
      for (const auto& t : st) near = near || std::hypot(x - t.x_avg, y - t.y_avg) < clear;
      if (near) continue;
      const double v = img.at(x, y);
      s += v;
      s2 += v * v;
      ++n;
    }
  return {s / n, std::sqrt(s2 / n - (s / n) * (s / n))};
}

TEST(FrameRenderer, SnrModeNoiseMatchesTheDefinition) {
  ScenarioConfig c = inertial_config();
  c.camera.width = c.camera.height = 384;
  c.noise.mode = NoiseMode::kSnr;
  c.noise.snr_db = 5.0;
  std::vector<CatalogStar> stars = {star_at(1, c, 100, 100, 2.0), star_at(2, c, 280, 120, 3.0),
                                    star_at(3, c, 190, 290, 4.0)};
  FrameRenderer r(c, StarCatalog::from_stars(stars));
  std::vector<StarTruth> st;
  FrameTruth ft;
  const Image signal = r.render_signal(0, &st, &ft);
  ASSERT_EQ(st.size(), 3u);
  // The reference amplitude measured on the noise-free image: each star's peak pixel.
  double amp = 0;
  for (const auto& s : st) {
    float peak = 0;
    for (int y = int(s.y_avg) - 5; y <= int(s.y_avg) + 5; ++y)
      for (int x = int(s.x_avg) - 5; x <= int(s.x_avg) + 5; ++x)
        peak = std::max(peak, signal.at(x, y));
    amp += peak / c.sensor.gain_e_per_adu;
  }
  amp /= 3;
  const Image img = r.render(0);
  const NoiseStats bg = background_stats(img, st, 12);
  EXPECT_NEAR(bg.sd, ft.noise_sigma_adu, 0.03 * ft.noise_sigma_adu);
  EXPECT_NEAR(20 * std::log10(amp / bg.sd), 5.0, 0.3);
  EXPECT_NEAR(bg.mean, c.sensor.bias_adu + r.background_e() / c.sensor.gain_e_per_adu,
              5 * bg.sd / std::sqrt(384.0 * 384.0 - 3 * 460));

  // The power definition: σ² = mean(signal²) / 10^(dB/10).
  c.noise.snr_reference = SnrReference::kImagePower;
  c.noise.snr_db = 0.0;
  FrameRenderer rp(c, StarCatalog::from_stars(stars));
  FrameTruth ftp;
  const Image sp = rp.render_signal(0, nullptr, &ftp);
  double p = 0;
  for (float v : sp.data) p += std::pow(v / c.sensor.gain_e_per_adu, 2);
  p /= static_cast<double>(sp.data.size());
  EXPECT_NEAR(ftp.noise_sigma_adu, std::sqrt(p), 1e-6 * std::sqrt(p));
  const NoiseStats bgp = background_stats(rp.render(0), st, 12);
  EXPECT_NEAR(bgp.sd, std::sqrt(p), 0.05 * std::sqrt(p));
}

TEST(FrameRenderer, PhysicalNoiseMatchesShotDarkAndReadNoise) {
  ScenarioConfig c = inertial_config();
  c.camera.width = c.camera.height = 320;
  c.noise.mode = NoiseMode::kPhysical;
  c.sensor.dark_current_e_s = 2000;  // 200 e- in 0.1 s, plus the sky
  c.sensor.read_noise_e = 15;
  c.sensor.gain_e_per_adu = 1.5;
  c.sensor.bias_adu = 500;
  FrameRenderer r(c, StarCatalog::from_stars({star_at(1, c, 160, 160, 3.0)}));
  std::vector<StarTruth> st;
  FrameTruth ft;
  const Image img = r.render(2, &st, &ft);
  const double bg_e = r.background_e();
  EXPECT_GT(bg_e, 200.0);
  const NoiseStats bg = background_stats(img, st, 12);
  const double expect_sd = std::sqrt(bg_e + 15.0 * 15.0) / 1.5;
  EXPECT_NEAR(bg.sd, expect_sd, 0.05 * expect_sd);
  EXPECT_NEAR(ft.noise_sigma_adu, expect_sd, 1e-9);
  EXPECT_NEAR(bg.mean, 500 + bg_e / 1.5, 0.5);
  // The star's total signal (background subtracted) ≈ its expected electrons / gain.
  double sum = 0;
  for (int y = 140; y <= 180; ++y)
    for (int x = 140; x <= 180; ++x) sum += img.at(x, y) - bg.mean;
  const double expect = st[0].photons / 1.5;
  EXPECT_NEAR(sum, expect, 5 * std::sqrt(st[0].photons + 41 * 41 * (bg_e + 225)) / 1.5);
}

TEST(FrameRenderer, SameSeedSameFrameOtherSeedOtherNoise) {
  ScenarioConfig c = inertial_config();
  c.camera.width = c.camera.height = 200;
  c.noise.mode = NoiseMode::kPhysical;
  std::vector<CatalogStar> stars = {star_at(1, c, 100, 100, 3.0)};
  FrameRenderer a(c, StarCatalog::from_stars(stars)), b(c, StarCatalog::from_stars(stars));
  EXPECT_EQ(a.render(4).data, b.render(4).data);
  EXPECT_NE(a.render(4).data, a.render(5).data);
  c.seed = 2;
  FrameRenderer d(c, StarCatalog::from_stars(stars));
  EXPECT_NE(a.render(4).data, d.render(4).data);
}

TEST(FrameRenderer, FrameInfoCarriesTimeAttitudeAndExposure) {
  ScenarioConfig c = inertial_config();
  c.camera.width = c.camera.height = 64;
  c.start_utc = "2016-07-02T23:59:59.5Z";
  c.imaging.frame_rate_hz = 2.0;
  FrameRenderer r(c, StarCatalog::from_stars({}));
  FrameTruth ft;
  const Image img = r.render(3, nullptr, &ft);
  EXPECT_EQ(*img.info.time_s, 1.5);
  EXPECT_EQ(*img.info.date_obs, "2016-07-03T00:00:01.000Z");
  EXPECT_EQ(*img.info.exposure_s, 0.1);
  EXPECT_NEAR(img.info.attitude->angularDistance(c.attitude.inertial_attitude), 0.0, 1e-12);
  EXPECT_EQ(ft.stars, 0);
  EXPECT_GT(ft.noise_sigma_adu, -1.0);
  EXPECT_THROW(r.render(-1), Error);
}

TEST(FrameRenderer, PaperPresetOnTheRealCatalogGivesLongCurvedArcs) {
  const ScenarioConfig c = scenario_preset("paper-0702");
  std::unique_ptr<FrameRenderer> r;
  try {
    r = std::make_unique<FrameRenderer>(FrameRenderer::create(c));
  } catch (const Error& e) {
    GTEST_SKIP() << "no star catalog: " << e.what();
  }
  std::vector<StarTruth> f0, f1, f2;
  const FrameTruth t0 = r->frame_truth(0, &f0);
  r->frame_truth(60, &f1);
  r->frame_truth(120, &f2);
  EXPECT_GE(t0.stars, 8);
  EXPECT_LE(t0.stars, 150);
  // Earth-pointing at ≈ 505 km: the sensor turns at the orbital rate, 360°/94.6 min.
  const double period_s = 2 * kPi * std::sqrt(std::pow(6878.137, 3) / kEarthMuKm3S2);
  EXPECT_NEAR(t0.omega_sensor.norm() * kRadToDeg, 360.0 / period_s, 0.0002);
  int long_arcs = 0;
  for (const StarTruth& a : f0) {
    const StarTruth* b = find(f1, a.hip);
    const StarTruth* d = find(f2, a.hip);
    if (!b || !d) continue;
    const Eigen::Vector2d p0(a.x_mid, a.y_mid), p1(b->x_mid, b->y_mid), p2(d->x_mid, d->y_mid);
    const double chord = (p2 - p0).norm();
    if (chord < 200) continue;
    ++long_arcs;
    // Sagitta: distance of the middle point from the chord; circles about the rotation axis
    // 45° from the boresight project to visibly curved conics.
    const Eigen::Vector2d dir = (p2 - p0) / chord;
    const Eigen::Vector2d rel = p1 - p0;
    const double sagitta = std::fabs(rel.x() * dir.y() - rel.y() * dir.x());
    EXPECT_GT(sagitta, 0.5) << a.hip;
  }
  EXPECT_GT(long_arcs, 0);
}

}  // namespace
}  // namespace startrail
