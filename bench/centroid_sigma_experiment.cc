// The extractor's centroid σ against the simulator's truth over a range of conditions (a
// program, not a test; the test is extract/sigma_calibration_test.cc on small settings):
//   centroid_sigma_experiment [--seeds N] [--frames F] [--method cog|iwcog|gauss|streak]
//                             [--csv FILE]
// For each condition: render F frames of each of N seeds (the `paper` preset with one
// change), extract (defaults: matched filter, k = 5, the chosen centroid method), match every
// point not touching the border to the true star within 1.5 px of its exposure-averaged
// position that has no other listed star within 8 px (an unresolved pair is not a centroid
// error), and report the RMS of the normalised error (x − x_mid)/σ, per axis, over all stars
// and by flux tercile (faint, middle, bright). 1 = the σ is right. --csv writes every
// matched star: condition, seed, frame, hip, vmag, flux, peak, pixels, sigma, ex, ey (px,
// against x_mid), smear_px, noise_sigma_adu (the frame's true noise).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/core/parallel.h"
#include "startrail/extract/extractor.h"
#include "startrail/geometry/rotation.h"
#include "startrail/simulate/frame_renderer.h"
#include "startrail/simulate/scenario.h"

namespace startrail {
namespace {

struct Condition {
  std::string name;
  std::function<void(ScenarioConfig&, ExtractOptions&)> apply;
};

std::vector<Condition> conditions() {
  auto slew = [](double deg_s) {
    return [deg_s](ScenarioConfig& c, ExtractOptions&) {
      c.attitude.slew_rate_body = Eigen::Vector3d(0.8, 0.5, 0.33).normalized() * deg_s * kDegToRad;
    };
  };
  auto psf = [](double s) {
    return [s](ScenarioConfig& c, ExtractOptions&) { c.imaging.psf_sigma_px = s; };
  };
  return {
      {"paper (PSF 1 px, smear <= 0.2 px)", [](ScenarioConfig&, ExtractOptions&) {}},
      {"PSF sigma 0.5 px", psf(0.5)},
      {"PSF sigma 0.7 px", psf(0.7)},
      {"PSF sigma 1.5 px", psf(1.5)},
      {"PSF sigma 2.5 px", psf(2.5)},
      {"slew 0.5 deg/s (2.5 px streaks)", slew(0.5)},
      {"slew 2 deg/s (10 px streaks)", slew(2.0)},
      {"noise x 5.6 (snr -10 dB)",
       [](ScenarioConfig& c, ExtractOptions&) { c.noise.snr_db = -10; }},
      {"noise x 5.6, PSF sigma given (1 px)",
       [](ScenarioConfig& c, ExtractOptions& o) {
         c.noise.snr_db = -10;
         o.centroid.psf_sigma = 1.0;
       }},
      {"physical noise, gain given",
       [](ScenarioConfig& c, ExtractOptions& o) {
         c.noise.mode = NoiseMode::kPhysical;
         o.centroid.gain = c.sensor.gain_e_per_adu;
       }},
  };
}

struct Star {
  double flux = 0, z2 = 0, e2 = 0, s2 = 0;  // z2 = (ex² + ey²)/σ², both axes
};

std::string zrms(std::vector<Star> v) {
  auto f = [](const std::vector<Star>& s, std::size_t a, std::size_t b) {
    double z = 0, e = 0, sg = 0;
    for (std::size_t i = a; i < b; ++i) z += s[i].z2, e += s[i].e2, sg += s[i].s2;
    const double n = static_cast<double>(b - a);
    return fmt::format("{:5.2f} ({:.4f}/{:.4f})", std::sqrt(z / (2 * n)), std::sqrt(e / (2 * n)),
                       std::sqrt(sg / n));
  };
  if (v.size() < 6) return "too few stars";
  std::sort(v.begin(), v.end(), [](const Star& a, const Star& b) { return a.flux < b.flux; });
  const std::size_t n = v.size(), k = n / 3;
  return fmt::format("{:6d} | {} | {} {} {}", n, f(v, 0, n), f(v, 0, k), f(v, k, 2 * k),
                     f(v, 2 * k, n));
}

int run(int argc, char** argv) {
  int seeds = 3, frames = 20;
  std::string method = "cog", csv;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc)
      seeds = std::atoi(argv[++i]);
    else if (a == "--frames" && i + 1 < argc)
      frames = std::atoi(argv[++i]);
    else if (a == "--method" && i + 1 < argc)
      method = argv[++i];
    else if (a == "--csv" && i + 1 < argc)
      csv = argv[++i];
    else
      throw Error(
          "usage: centroid_sigma_experiment [--seeds N] [--frames F] [--method M] [--csv FILE]");
  }
  const auto m = parse_centroid_method(method);
  if (!m || seeds < 1 || frames < 1) throw Error("bad --method, --seeds or --frames");
  std::FILE* out = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
  if (!csv.empty() && !out) throw Error("cannot write " + csv);
  if (out)
    std::fprintf(out,
                 "condition,seed,frame,hip,vmag,flux,peak,pixels,sigma,ex,ey,smear_px,"
                 "noise_sigma_adu\n");
  std::printf(
      "method %s, %d seeds x %d frames per condition; RMS of error/sigma per axis "
      "(error RMS / sigma RMS, px)\n",
      method.c_str(), seeds, frames);
  std::printf("%-34s %6s | %-22s | %-22s %-22s %-22s\n", "condition", "stars", "all", "faint",
              "middle", "bright");
  for (const Condition& cond : conditions()) {
    std::vector<Star> stars;
    for (int s = 1; s <= seeds; ++s) {
      ScenarioConfig cfg = scenario_preset("paper");
      cfg.seed = cfg.attitude.seed = static_cast<std::uint64_t>(s);
      cfg.imaging.frames = frames;
      ExtractOptions o;
      o.method = *m;
      cond.apply(cfg, o);
      const FrameRenderer r = FrameRenderer::create(cfg);
      std::vector<std::vector<Star>> per(static_cast<std::size_t>(frames));
      std::vector<std::string> rows(static_cast<std::size_t>(frames));
      parallel_for(static_cast<std::size_t>(frames), [&](std::size_t fi) {
        std::vector<StarTruth> truth;
        FrameTruth ft;
        const Image img = r.render(static_cast<int>(fi), &truth, &ft);
        for (const StarPoint& p : extract_star_points(img, o).points) {
          if ((p.flags & kFlagEdge) || !(p.sigma_xy > 0)) continue;
          const StarTruth* best = nullptr;
          double bd = 1.5;
          for (const StarTruth& t : truth) {
            const double d = std::hypot(p.x - t.x_avg, p.y - t.y_avg);
            if (d < bd) bd = d, best = &t;
          }
          if (!best) continue;
          bool alone = true;
          for (const StarTruth& t : truth)
            if (&t != best && std::hypot(best->x_avg - t.x_avg, best->y_avg - t.y_avg) < 8)
              alone = false;
          if (!alone) continue;
          const double ex = p.x - best->x_mid, ey = p.y - best->y_mid;
          per[fi].push_back({p.flux, (ex * ex + ey * ey) / (p.sigma_xy * p.sigma_xy),
                             ex * ex + ey * ey, p.sigma_xy * p.sigma_xy});
          if (out)
            rows[fi] += fmt::format(
                "{},{},{},{},{:.3f},{:.1f},{:.1f},{},{:.6f},{:.6f},{:.6f},{:.3f},"
                "{:.4f}\n",
                cond.name, s, fi, best->hip, best->vmag, p.flux, p.peak, p.pixels, p.sigma_xy, ex,
                ey, best->smear_px, ft.noise_sigma_adu);
        }
      });
      for (std::size_t fi = 0; fi < per.size(); ++fi) {
        stars.insert(stars.end(), per[fi].begin(), per[fi].end());
        if (out) std::fputs(rows[fi].c_str(), out);
      }
    }
    std::printf("%-34s %s\n", cond.name.c_str(), zrms(stars).c_str());
    std::fflush(stdout);
  }
  if (out) std::fclose(out);
  return 0;
}

}  // namespace
}  // namespace startrail

int main(int argc, char** argv) {
  try {
    return startrail::run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "centroid_sigma_experiment: %s\n", e.what());
    return 1;
  }
}
