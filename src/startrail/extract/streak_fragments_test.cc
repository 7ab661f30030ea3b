// Streaked frames against synthetic truth (synthetic_test_frames.h): fragments of faint
// streaks merged into one point at the streak's centre, distinct aligned stars kept apart,
// static frames untouched.
#include "startrail/extract/streak_fragments.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "startrail/core/random.h"
#include "startrail/core/star_point.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/synthetic_test_frames.h"

namespace startrail {
namespace {

struct TrueStreak {
  double x, y, length, angle, flux;
};

// A frame of streaks (σ = 1 px PSF): `bright` references of 20000–60000 e⁻ and `faint` ones
// of faint_flux e⁻, all of length L at `angle` (or, with roll, tangential about the centre
// with a length growing with the radius), on a sky of 100 e⁻ with read noise 5 e⁻.
struct StreakFrame {
  Image image;
  std::vector<TrueStreak> stars;
  std::vector<bool> faint;
};

StreakFrame make_frame(std::uint64_t seed, int size, int bright, int faint, double length,
                       double angle, double faint_flux, bool roll = false) {
  StreakFrame f;
  f.image = Image(size, size);
  auto rng = make_rng(seed);
  std::uniform_real_distribution<double> pos(25, size - 25), lf(std::log(2e4), std::log(6e4));
  auto place = [&](double flux, bool is_faint) {
    // Keep the stars apart (≥ 3 L between centres) so each truth star is unambiguous.
    for (int attempt = 0; attempt < 200; ++attempt) {
      const double x = pos(rng), y = pos(rng);
      bool clear = true;
      for (const TrueStreak& s : f.stars)
        if (std::hypot(s.x - x, s.y - y) < 3 * length) clear = false;
      if (!clear) continue;
      double a = angle, l = length;
      if (roll) {  // rotation about the frame centre: tangential streaks, L ∝ radius
        const double dx = x - 0.5 * size, dy = y - 0.5 * size;
        a = std::atan2(dy, dx) + M_PI / 2;
        l = length * std::hypot(dx, dy) / (0.35 * size);
      }
      synthetic::add_streak(f.image, x, y, l, a, 1.0, flux);
      f.stars.push_back({x, y, l, a, flux});
      f.faint.push_back(is_faint);
      return;
    }
  };
  for (int i = 0; i < bright; ++i) place(std::exp(lf(rng)), false);
  for (int i = 0; i < faint; ++i) place(faint_flux, true);
  synthetic::add_noise(f.image, rng, 100, 5);
  return f;
}

// Points of each truth star: those within 2.5 px across and L/2 + 3 px along its segment.
struct Census {
  int stars = 0, detected = 0, fragmented = 0, unassigned = 0;
  double sum_sq_error = 0;  // of every assigned point, px²
  int assigned = 0;
  double rms() const { return assigned ? std::sqrt(sum_sq_error / assigned) : NAN; }
};

Census census(const StreakFrame& f, const std::vector<StarPoint>& points, bool faint_only) {
  Census c;
  std::vector<int> count(f.stars.size(), 0);
  for (const StarPoint& p : points) {
    int best = -1;
    double best_d = 1e9;
    for (std::size_t i = 0; i < f.stars.size(); ++i) {
      const TrueStreak& s = f.stars[i];
      const double dx = p.x - s.x, dy = p.y - s.y;
      const double a = dx * std::cos(s.angle) + dy * std::sin(s.angle);
      const double t = -dx * std::sin(s.angle) + dy * std::cos(s.angle);
      if (std::fabs(t) > 2.5 || std::fabs(a) > 0.5 * s.length + 3) continue;
      const double d = std::hypot(dx, dy);
      if (d < best_d) best_d = d, best = static_cast<int>(i);
    }
    if (best < 0) {
      ++c.unassigned;
      continue;
    }
    if (faint_only && !f.faint[static_cast<std::size_t>(best)]) continue;
    ++count[static_cast<std::size_t>(best)];
    c.sum_sq_error += best_d * best_d;
    ++c.assigned;
  }
  for (std::size_t i = 0; i < f.stars.size(); ++i) {
    if (faint_only && !f.faint[i]) continue;
    ++c.stars;
    c.detected += count[i] > 0;
    c.fragmented += count[i] >= 2;
  }
  return c;
}

ExtractResult extract(const Image& img, bool streaks) {
  ExtractOptions o;
  o.streaks.enabled = streaks;
  return extract_star_points(img, o);
}

TEST(StreakField, MeasuresLengthAndDirectionOfTheBrightStreaks) {
  for (const double angle : {0.5, -1.2}) {
    const StreakFrame f = make_frame(11, 512, 12, 0, 10.0, angle, 0);
    const BackgroundMap bg = estimate_background(f.image);
    const DetectionResult det = detect_components(f.image, bg);
    const StreakField field = measure_streak_field(f.image, det.components);
    ASSERT_TRUE(field.streaked);
    EXPECT_EQ(field.references.size(), 12u);
    // The segment's L²/12 is the major minus the minor variance of the intensity moments,
    // so L is unbiased by the PSF; the aperture's cut at 5 % of the peak shortens it a little.
    EXPECT_NEAR(field.length, 10.0, 0.8);
    EXPECT_NEAR(field.sigma, std::sqrt(1 + 1.0 / 12), 0.15);
    for (const double x : {60.0, 256.0, 450.0}) {
      const LocalStreak st = field.at(x, 300, 5);
      EXPECT_NEAR(st.angle(), angle, 0.02);
      EXPECT_NEAR(st.length, 10.0, 0.8);
    }
  }
}

// Faint streaks (700 e⁻ over 10 px: peak ≈ 2.4σ per pixel) break into pieces or are cut by
// the threshold: their points fall 1–3 px along the streak from its centre.
TEST(StreakFragments, FaintStreaksGiveOnePointAtTheCentre) {
  Census off_total, on_total;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const StreakFrame f = make_frame(seed, 512, 12, 40, 10.0, 0.5, 700);
    const Census off = census(f, extract(f.image, false).points, true);
    const ExtractResult on_r = extract(f.image, true);
    ASSERT_TRUE(on_r.diagnostics.streaked);
    const Census on = census(f, on_r.points, true);
    off_total.stars += off.stars;
    off_total.detected += off.detected;
    off_total.fragmented += off.fragmented;
    off_total.sum_sq_error += off.sum_sq_error;
    off_total.assigned += off.assigned;
    on_total.stars += on.stars;
    on_total.detected += on.detected;
    on_total.fragmented += on.fragmented;
    on_total.sum_sq_error += on.sum_sq_error;
    on_total.assigned += on.assigned;
  }
  // The frames do fragment without the streak path, and almost never with it.
  // Measured: 7 of 155 detected stars fragmented, RMS 1.34 px → 0 fragmented, 0.67 px.
  EXPECT_GE(off_total.fragmented, 4) << "stars " << off_total.stars;
  EXPECT_LE(on_total.fragmented, 1);
  EXPECT_EQ(on_total.detected, off_total.detected);
  EXPECT_LT(on_total.rms(), 0.6 * off_total.rms())
      << "rms on " << on_total.rms() << " off " << off_total.rms();
}

// Error / σ of the re-centred points, the frames' gain given (photon noise in σ).
TEST(StreakFragments, UncertaintyOfCentredPointsIsCalibrated) {
  double z2 = 0;
  int n = 0;
  for (std::uint64_t seed = 21; seed <= 23; ++seed) {
    const StreakFrame f = make_frame(seed, 512, 12, 40, 10.0, -1.1, 900);
    ExtractOptions o;
    o.centroid.gain = 1;  // the frames' (e⁻ = ADU): photon noise in the σ
    for (const StarPoint& p : extract_star_points(f.image, o).points) {
      if (!(p.flags & kFlagStreak) || !(p.sigma_xy > 0)) continue;
      double best = 1e9;
      for (const TrueStreak& s : f.stars) best = std::min(best, std::hypot(p.x - s.x, p.y - s.y));
      if (best > 3) continue;
      z2 += best * best / (2 * p.sigma_xy * p.sigma_xy);  // radial error, σ per axis
      ++n;
    }
  }
  ASSERT_GT(n, 100);
  const double z = std::sqrt(z2 / n);
  EXPECT_GT(z, 0.75);
  EXPECT_LT(z, 1.3);
}

// Two real stars on one line along the streaks, centres D > L apart: faint (900 e⁻) at
// D = 1.3, 1.5, 2 L (3, 5 and 10 px between the ends of their segments), bright (5000 e⁻,
// whose wings join the two below 2 L in one component already at detection) at 2 and 2.5 L:
// one point at each star, none merged, none between them.
TEST(StreakFragments, AlignedDistinctStarsStayTwo) {
  for (const double flux : {900.0, 5000.0}) {
    for (const double d :
         flux < 1000 ? std::vector<double>{13, 15, 20} : std::vector<double>{20, 25}) {
      for (std::uint64_t seed = 31; seed <= 33; ++seed) {
        StreakFrame f = make_frame(seed, 512, 12, 0, 10.0, 0.5, 0);
        const double angle = 0.5, x0 = 256, y0 = 256;
        const double x1 = x0 + d * std::cos(angle), y1 = y0 + d * std::sin(angle);
        Image extra(512, 512);
        synthetic::add_streak(extra, x0, y0, 10, angle, 1.0, flux);
        synthetic::add_streak(extra, x1, y1, 10, angle, 1.0, flux);
        for (std::size_t i = 0; i < extra.data.size(); ++i) f.image.data[i] += extra.data[i];
        auto count = [&](const ExtractResult& r, int& near0, int& near1, int& between) {
          near0 = near1 = between = 0;
          for (const StarPoint& p : r.points) {
            const double d0 = std::hypot(p.x - x0, p.y - y0), d1 = std::hypot(p.x - x1, p.y - y1);
            if (std::min(d0, d1) > 8) continue;
            EXPECT_FALSE(p.flags & kFlagMerged) << flux << " " << d << " " << seed;
            if (d0 < 1.5)
              ++near0;
            else if (d1 < 1.5)
              ++near1;
            else
              ++between;
          }
        };
        const ExtractResult on = extract(f.image, true);
        ASSERT_TRUE(on.diagnostics.streaked);
        int n0, n1, nb, m0, m1, mb;
        count(on, n0, n1, nb);
        count(extract(f.image, false), m0, m1, mb);
        // Without the streak path: separate components, a point near each (the test is real).
        EXPECT_EQ(m0, 1) << "flux " << flux << " d " << d << " seed " << seed;
        EXPECT_EQ(m1, 1) << "flux " << flux << " d " << d << " seed " << seed;
        EXPECT_EQ(n0, 1) << "flux " << flux << " d " << d << " seed " << seed;
        EXPECT_EQ(n1, 1) << "flux " << flux << " d " << d << " seed " << seed;
        EXPECT_EQ(nb, 0) << "flux " << flux << " d " << d << " seed " << seed;
        EXPECT_EQ(mb, 0) << "flux " << flux << " d " << d << " seed " << seed;
      }
    }
  }
}

// Noise maxima along one streak flag it blended (detection.h); the streak explains them, so
// the flag is cleared; two streaks side by side (4 px across, one component) stay blended.
TEST(StreakFragments, BlendFlagRetestedAlongTheStreak) {
  int flagged_off = 0, flagged_on = 0, pairs = 0, pairs_flagged_off = 0, pairs_flagged_on = 0;
  for (std::uint64_t seed = 61; seed <= 64; ++seed) {
    StreakFrame f = make_frame(seed, 512, 12, 30, 12.0, 0.3, 3000);
    const double angle = 0.3, x0 = 200, y0 = 470;
    Image extra(512, 512);
    synthetic::add_streak(extra, x0, y0, 12, angle, 1.0, 30000);
    synthetic::add_streak(extra, x0 - 4 * std::sin(angle), y0 + 4 * std::cos(angle), 12, angle, 1.0,
                          30000);
    for (std::size_t i = 0; i < extra.data.size(); ++i) f.image.data[i] += extra.data[i];
    auto count = [&](const ExtractResult& r, int& flagged, int& pair_flagged) {
      for (const StarPoint& p : r.points) {
        const bool pair = std::hypot(p.x - x0, p.y - y0) < 6;
        if (pair) {
          pairs += 1;
          pair_flagged += (p.flags & kFlagBlended) != 0;
        } else {
          flagged += (p.flags & kFlagBlended) != 0;
        }
      }
    };
    count(extract(f.image, false), flagged_off, pairs_flagged_off);
    count(extract(f.image, true), flagged_on, pairs_flagged_on);
  }
  EXPECT_EQ(pairs, 8);  // one point for the pair, with and without, on each seed
  EXPECT_EQ(pairs_flagged_off, 4);
  EXPECT_EQ(pairs_flagged_on, 4);
  EXPECT_GE(flagged_off, 10);  // the single streaks: flagged by noise maxima without
  EXPECT_LE(flagged_on, flagged_off / 5);
}

// A roll about the boresight turns the streaks across the field: the local direction (the
// nearest references) follows it, so the faint ones are still merged and centred.
TEST(StreakFragments, FollowsTheDirectionAcrossTheFieldInARoll) {
  const StreakFrame f = make_frame(41, 512, 24, 30, 10.0, 0, 750, true);
  const ExtractResult on_r = extract(f.image, true);
  ASSERT_TRUE(on_r.diagnostics.streaked);
  const Census off = census(f, extract(f.image, false).points, true);
  const Census on = census(f, on_r.points, true);
  EXPECT_LE(on.fragmented, off.fragmented);
  EXPECT_LE(on.fragmented, 1);
  EXPECT_LT(on.rms(), off.rms());
}

// Round stars (static frames): the gate stops the streak path, points identical bit for bit.
TEST(StreakFragments, StaticFramesUnchanged) {
  for (std::uint64_t seed = 51; seed <= 53; ++seed) {
    Image img(512, 512);
    auto rng = make_rng(seed);
    std::uniform_real_distribution<double> pos(10, 502), lf(std::log(300.0), std::log(6e4));
    for (int i = 0; i < 60; ++i)
      synthetic::add_star(img, pos(rng), pos(rng), 1.0, std::exp(lf(rng)));
    // Short smears (2 px, as a slow Earth-pointing sensor has) count as round too.
    for (int i = 0; i < 20; ++i)
      synthetic::add_streak(img, pos(rng), pos(rng), 2.0, 0.3, 1.0, std::exp(lf(rng)));
    synthetic::add_noise(img, rng, 100, 5);
    const ExtractResult on = extract(img, true), off = extract(img, false);
    EXPECT_FALSE(on.diagnostics.streaked);
    ASSERT_EQ(on.points.size(), off.points.size());
    for (std::size_t i = 0; i < on.points.size(); ++i) {
      EXPECT_EQ(on.points[i].x, off.points[i].x);
      EXPECT_EQ(on.points[i].y, off.points[i].y);
      EXPECT_EQ(on.points[i].flux, off.points[i].flux);
      EXPECT_EQ(on.points[i].sigma_xy, off.points[i].sigma_xy);
      EXPECT_EQ(on.points[i].flags, off.points[i].flags);
    }
  }
}

TEST(StreakWeightedCentroid, ConvergesFromAFragmentAtOneEnd) {
  Image img(128, 128);
  synthetic::add_streak(img, 60.3, 70.6, 12, 0.8, 1.0, 20000);
  LocalStreak st;
  st.ux = std::cos(0.8);
  st.uy = std::sin(0.8);
  st.length = 12;
  st.sigma = std::sqrt(1 + 1.0 / 12);
  // Start 5 px along the streak from its centre (a piece at one end).
  const StreakCentroid c =
      streak_weighted_centroid(img, 60.3 + 5 * st.ux, 70.6 + 5 * st.uy, st, 0, 1, 0, 0);
  ASSERT_TRUE(c.ok);
  EXPECT_NEAR(c.x, 60.3, 0.01);
  EXPECT_NEAR(c.y, 70.6, 0.01);
  EXPECT_NEAR(c.flux, 20000, 200);
}

}  // namespace
}  // namespace startrail
