// Blend splitting against simulated truth: close pairs resolved into two stars, single stars
// (faint, bright, saturated, streaked) never split. The pair table printed by
// BlendSplit.PairsAgainstTruth is the figure quoted in the report.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "startrail/core/star_point.h"
#include "startrail/extract/blend_split.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/synthetic_test_frames.h"

namespace startrail {
namespace {

constexpr double kPsfSigma = 1.0;     // px
constexpr double kBackground = 100;   // e⁻ (= ADU)
constexpr double kReadNoise = 5;      // e⁻; pixel σ ≈ 11.2 e⁻ on the background
constexpr double kPrimaryFlux = 1e4;  // e⁻: peak ≈ 130 σ; a 1:10 secondary peaks at ≈ 13 σ

ExtractOptions options(bool split) {
  ExtractOptions o;
  o.background.tile_size = 32;
  o.background.sample_step = 1;  // small frames: every pixel for the tiles' σ
  o.split.enabled = split;
  return o;
}

struct Truth {
  double x, y;
};

double distance(const StarPoint& p, const Truth& t) { return std::hypot(p.x - t.x, p.y - t.y); }

// Distance from t to the nearest point (infinity when there is none).
double nearest(const std::vector<StarPoint>& pts, const Truth& t) {
  double d = INFINITY;
  for (const auto& p : pts) d = std::min(d, distance(p, t));
  return d;
}

Image pair_frame(double separation, double ratio, double angle, std::mt19937_64& rng, Truth& a,
                 Truth& b) {
  Image img(64, 64);
  std::uniform_real_distribution<double> sub(-0.5, 0.5);
  const double cx = 32 + sub(rng), cy = 32 + sub(rng);
  a = {cx - 0.5 * separation * std::cos(angle), cy - 0.5 * separation * std::sin(angle)};
  b = {cx + 0.5 * separation * std::cos(angle), cy + 0.5 * separation * std::sin(angle)};
  synthetic::add_star(img, a.x, a.y, kPsfSigma, kPrimaryFlux);
  synthetic::add_star(img, b.x, b.y, kPsfSigma, kPrimaryFlux / ratio);
  synthetic::add_noise(img, rng, kBackground, kReadNoise);
  return img;
}

TEST(BlendSplit, PairsAgainstTruth) {
  const double separations[] = {2, 3, 4, 6, 8};
  const double ratios[] = {1, 3, 10};
  constexpr int kSeeds = 6;
  std::printf("sep  ratio | split: resolved  err_A   err_B | unsplit: resolved  err_A  B_found\n");
  for (double sep : separations)
    for (double ratio : ratios) {
      int resolved = 0, resolved_unsplit = 0, b_found_unsplit = 0;
      double err_a = 0, err_b = 0, max_a = 0, max_b = 0, err_a_unsplit = 0;
      for (int seed = 0; seed < kSeeds; ++seed) {
        std::mt19937_64 rng(1000 * static_cast<unsigned>(sep) + 10 * static_cast<unsigned>(ratio) +
                            static_cast<unsigned>(seed));
        Truth a, b;
        const Image img = pair_frame(sep, ratio, 0.7 * seed, rng, a, b);
        const ExtractResult with = extract_star_points(img, options(true));
        const ExtractResult without = extract_star_points(img, options(false));
        // Resolved: a point within 1 px of each star.
        auto two_matched = [&](const std::vector<StarPoint>& pts) {
          return nearest(pts, a) < 1.0 && nearest(pts, b) < 1.0;
        };
        if (two_matched(with.points)) {
          ++resolved;
          const double da = nearest(with.points, a), db = nearest(with.points, b);
          err_a += da;
          err_b += db;
          max_a = std::max(max_a, da);
          max_b = std::max(max_b, db);
        }
        resolved_unsplit += two_matched(without.points);
        b_found_unsplit += nearest(without.points, b) < 2.0;
        err_a_unsplit += nearest(without.points, a);
        // At most one point more than without splitting (the second star).
        EXPECT_LE(with.points.size(), without.points.size() + 1)
            << "sep " << sep << " ratio " << ratio;
        if (std::getenv("BLEND_SPLIT_DEBUG")) {
          std::printf("  seed %d truth A %.2f %.2f B %.2f %.2f unsplit %zu\n", seed, a.x, a.y, b.x,
                      b.y, without.points.size());
          for (const auto& p : with.points)
            std::printf("    pt %.2f %.2f flux %.0f flags %u px %d\n", p.x, p.y, p.flux, p.flags,
                        p.pixels);
        }
      }
      std::printf("%3.0f  1:%-3.0f |        %d/%d  %6.3f  %6.3f |          %d/%d  %6.3f  %d/%d\n",
                  sep, ratio, resolved, kSeeds, resolved ? err_a / resolved : NAN,
                  resolved ? err_b / resolved : NAN, resolved_unsplit, kSeeds,
                  err_a_unsplit / kSeeds, b_found_unsplit, kSeeds);
      // What holds: pairs ≥ 3 px apart at up to 1:3, and ≥ 4 px at 1:10, are resolved on
      // every seed, the brighter star within 0.1 px of the truth, the fainter within 0.15 px
      // (≤ 1:3) or 0.4 px (1:10, a 13 σ peak; measured ≤ 0.28); splitting never loses a pair
      // the detection already separated.
      if ((sep >= 3 && ratio <= 3) || sep >= 4) {
        EXPECT_EQ(resolved, kSeeds) << "sep " << sep << " ratio 1:" << ratio;
        EXPECT_LT(max_a, 0.1) << "sep " << sep << " ratio 1:" << ratio;
        EXPECT_LT(max_b, ratio <= 3 ? 0.15 : 0.4) << "sep " << sep << " ratio 1:" << ratio;
      }
      EXPECT_GE(resolved, resolved_unsplit) << "sep " << sep << " ratio 1:" << ratio;
    }
}

// Many single stars, faint to saturated and smeared: no star point is ever split.
TEST(BlendSplit, SingleStarsNeverSplit) {
  struct Case {
    const char* name;
    double flux, length, saturation;
  };
  const Case cases[] = {
      {"faint", 400, 0, 65535},        // peak ≈ 5 σ
      {"moderate", 3000, 0, 65535},    // ≈ 40 σ
      {"bright", 1e5, 0, 65535},       // ≈ 1300 σ: photon noise dominates the core
      {"saturated", 1e6, 0, 20000},    // a flat top of ~3 × 3 pixels
      {"streak 6 px", 2e4, 6, 65535},  // smeared stars in the default (CoG) mode
      {"streak 12 px", 2e4, 12, 65535}, {"faint streak", 3000, 8, 65535},
  };
  constexpr int kFrames = 2, kGrid = 5;  // 25 stars per 240² frame, 40 px apart
  int candidates_total = 0;
  for (const Case& k : cases) {
    int stars = 0, candidates = 0, split = 0, found = 0, split_unscreened = 0;
    for (int f = 0; f < kFrames; ++f) {
      std::mt19937_64 rng(77 + static_cast<unsigned>(f));
      std::uniform_real_distribution<double> sub(-0.5, 0.5), turn(0, M_PI);
      Image img(240, 240);
      img.info.saturation = k.saturation;
      std::vector<Truth> truth;
      for (int i = 0; i < kGrid; ++i)
        for (int j = 0; j < kGrid; ++j) {
          const Truth t{40.0 + 40 * i + sub(rng), 40.0 + 40 * j + sub(rng)};
          synthetic::add_streak(img, t.x, t.y, k.length, turn(rng), kPsfSigma, k.flux);
          truth.push_back(t);
        }
      synthetic::add_noise(img, rng, kBackground, kReadNoise);
      for (float& v : img.data) v = std::min(v, static_cast<float>(k.saturation));
      const ExtractResult r = extract_star_points(img, options(true));
      if (f == 0) {  // the decision rule alone: every star fitted, no pre-test
        ExtractOptions all = options(true);
        all.split.screen_sigma = 0;
        all.split.min_ellipticity = 0;
        split_unscreened += extract_star_points(img, all).diagnostics.split;
      }
      stars += static_cast<int>(truth.size());
      candidates += r.diagnostics.split_candidates;
      split += r.diagnostics.split;
      for (const Truth& t : truth) found += nearest(r.points, t) < 2.0;
      if (std::getenv("BLEND_SPLIT_DEBUG"))
        for (const auto& p : r.points)
          if (p.flags & kFlagSplit)
            std::printf("  split %.2f %.2f flux %.0f peak %.0f\n", p.x, p.y, p.flux, p.peak);
    }
    std::printf(
        "%-13s stars %3d found %3d candidates %3d split %d; without the pre-test: %d of %d split\n",
        k.name, stars, found, candidates, split, split_unscreened, kGrid * kGrid);
    EXPECT_EQ(split, 0) << k.name;
    EXPECT_EQ(split_unscreened, 0) << k.name;
    candidates_total += candidates;
  }
  EXPECT_GT(candidates_total, 0);  // the fits did run on some (bright, streaked) stars
}

TEST(BlendSplit, OffInStreakModeAndWhenDisabled) {
  std::mt19937_64 rng(5);
  Truth a, b;
  const Image img = pair_frame(5, 1, 0.3, rng, a, b);
  ExtractOptions o = options(true);
  EXPECT_EQ(extract_star_points(img, o).points.size(), 2u);
  o.method = CentroidMethod::kStreak;
  EXPECT_EQ(extract_star_points(img, o).points.size(), 1u);
  EXPECT_EQ(extract_star_points(img, options(false)).points.size(), 1u);
}

}  // namespace
}  // namespace startrail
