// The centre of gravity's reported σ (sigma_xy, centroid.h cog_sigma) against the true error
// over many stars: the RMS of the normalised error (x̂ − x)/σ per axis must be ≈ 1 (here
// within 0.8–1.25) for static and smeared stars, small and wide PSFs, faint and bright,
// integer (quantised) and float frames. Synthetic frames (synthetic_test_frames.h): a grid
// of stars at random sub-pixel phases on a flat background with white Gaussian noise.
// bench/centroid_sigma_experiment does the same on the simulator's frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "startrail/core/random.h"
#include "startrail/extract/extractor.h"
#include "startrail/extract/synthetic_test_frames.h"

namespace startrail {
namespace {

struct Case {
  const char* name;
  double psf_sigma;           // px
  double streak_px;           // 0 = static
  double noise_adu;           // white noise σ
  bool integer;               // round the frame to integers (a 16-bit sensor)
  double flux_min, flux_max;  // ADU, log-uniform
};

struct Normalised {
  double sum_z2 = 0, sum_e2 = 0, sum_s2 = 0;
  int n = 0;
  double rms() const { return std::sqrt(sum_z2 / (2.0 * n)); }
};

// Normalised error RMS for the faint half and the bright half of the stars.
void measure(const Case& c, Normalised& faint, Normalised& bright) {
  const int side = 512, grid = 7, frames = 5;
  const double spacing = 70, bias = 10000;
  auto rng = make_rng(17, static_cast<std::uint64_t>(c.psf_sigma * 100 + c.streak_px * 7 +
                                                     c.noise_adu * 13 + c.integer));
  std::uniform_real_distribution<double> phase(-0.5, 0.5), u(0, 1), turn(0, M_PI);
  std::normal_distribution<double> normal(0, 1);
  const double split = std::sqrt(c.flux_min * c.flux_max);
  for (int f = 0; f < frames; ++f) {
    Image img(side, side);
    struct PlantedStar {
      double x, y, flux;
    };
    std::vector<PlantedStar> truth;
    for (int i = 0; i < grid; ++i)
      for (int j = 0; j < grid; ++j) {
        const double x = 46 + spacing * i + phase(rng), y = 46 + spacing * j + phase(rng);
        const double flux = c.flux_min * std::pow(c.flux_max / c.flux_min, u(rng));
        const double angle = turn(rng);
        if (c.streak_px > 0)
          synthetic::add_streak(img, x, y, c.streak_px, angle, c.psf_sigma, flux);
        else
          synthetic::add_star(img, x, y, c.psf_sigma, flux);
        truth.push_back({x, y, flux});
      }
    for (float& v : img.data) {
      const double s = bias + v + c.noise_adu * normal(rng);
      v = static_cast<float>(c.integer ? std::round(s) : s);
    }
    const ExtractResult r = extract_star_points(img);
    for (const PlantedStar& t : truth) {
      const StarPoint* best = nullptr;
      double d = 1.5;
      for (const StarPoint& p : r.points)
        if (std::hypot(p.x - t.x, p.y - t.y) < d) {
          d = std::hypot(p.x - t.x, p.y - t.y);
          best = &p;
        }
      ASSERT_NE(best, nullptr) << c.name << ": star at " << t.x << ", " << t.y << " missed";
      ASSERT_GT(best->sigma_xy, 0);
      const double e2 = (best->x - t.x) * (best->x - t.x) + (best->y - t.y) * (best->y - t.y);
      Normalised& n = t.flux < split ? faint : bright;
      n.sum_z2 += e2 / (best->sigma_xy * best->sigma_xy);
      n.sum_e2 += e2;
      n.sum_s2 += best->sigma_xy * best->sigma_xy;
      ++n.n;
    }
  }
}

TEST(SigmaCalibration, CentreOfGravitySigmaMatchesTheErrorAgainstTruth) {
  // Peak SNR: flux / (2π σ_psf²) / noise (static), e.g. 600 ADU at σ 1 px and 1.7 ADU: 56.
  const Case cases[] = {
      {"paper-like: PSF 1 px, 1.7 ADU on integers", 1.0, 0, 1.7, true, 600, 6000},
      {"PSF 1 px, 1.1 ADU on integers (MAD over-estimates)", 1.0, 0, 1.1, true, 400, 4000},
      {"PSF 0.7 px, float frame", 0.7, 0, 5.0, false, 1500, 15000},
      {"PSF 2 px, integers", 2.0, 0, 1.7, true, 1500, 15000},
      {"faint: PSF 1 px, peak SNR 12-40", 1.0, 0, 8.0, false, 600, 2000},
      {"streak 10 px, PSF 1 px, integers", 1.0, 10, 1.7, true, 1500, 15000},
      {"streak 4 px, PSF 1.2 px, float", 1.2, 4, 4.0, false, 2000, 20000},
  };
  std::printf("%-52s %22s %22s\n", "case", "faint: z (err/sigma)", "bright: z (err/sigma)");
  for (const Case& c : cases) {
    Normalised faint, bright;
    measure(c, faint, bright);
    if (HasFatalFailure()) return;
    std::printf("%-52s %6.3f (%.4f/%.4f) %6.3f (%.4f/%.4f)\n", c.name, faint.rms(),
                std::sqrt(faint.sum_e2 / (2 * faint.n)), std::sqrt(faint.sum_s2 / faint.n),
                bright.rms(), std::sqrt(bright.sum_e2 / (2 * bright.n)),
                std::sqrt(bright.sum_s2 / bright.n));
    ASSERT_GT(faint.n, 60) << c.name;
    ASSERT_GT(bright.n, 60) << c.name;
    for (const Normalised* n : {&faint, &bright}) {
      EXPECT_GT(n->rms(), 0.8) << c.name << (n == &faint ? " faint" : " bright");
      EXPECT_LT(n->rms(), 1.25) << c.name << (n == &faint ? " faint" : " bright");
    }
  }
}

}  // namespace
}  // namespace startrail
