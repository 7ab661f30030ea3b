// Accuracy of the kinematic correction model over many seeds (not a CI test):
//   kinematic_experiment [paper|slew|jitter|all] [--seeds N]
// Each seed draws another random sky (≈ 5000 stars to V = 6) and other noise. Prints mean ±
// standard deviation over the seeds of: RMS error of the star points against the
// simulator's mid-exposure truth, along and across the direction of motion, before
// (measured) and after (corrected); the worst relative rate error per run; the RMS of
// error/σ of the corrected points; the RMS over frames and axes of the rate's error / its σ
// and the fraction of frames whose three rate errors are all within 3 σ; misfit frames.
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/correct/kinematic_model.h"
#include "startrail/correct/kinematic_test_data.h"

namespace startrail {
namespace {

struct Stat {
  std::vector<double> v;
  void add(double x) { v.push_back(x); }
  double mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / static_cast<double>(v.size());
  }
  double sd() const {
    if (v.size() < 2) return 0;
    const double m = mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size() - 1));
  }
  std::string str(const char* fmt = "%.4f") const {
    char a[64], b[64];
    std::snprintf(a, sizeof a, fmt, mean());
    std::snprintf(b, sizeof b, fmt, sd());
    return std::string(a) + " ± " + b;
  }
};

struct Row {
  Stat before_along, before_across, after_along, after_across, rate, normalised, misfit,
      trajectories, order, chi2, rate_normalised, rate_covered;
};

void run(const ScenarioConfig& base, int seeds, Row& row, bool model_exposure = true) {
  for (int s = 1; s <= seeds; ++s) {
    ScenarioConfig cfg = base;
    cfg.seed = static_cast<std::uint64_t>(s);
    cfg.attitude.seed = static_cast<std::uint64_t>(s);
    const auto c = testing::simulate_case(cfg, testing::random_sky(5000, 1000u + s));
    KinematicTiming t{cfg.imaging.exposure_s, cfg.imaging.line_time_s};
    if (!model_exposure) t = KinematicTiming{0, 0};
    KinematicResult r;
    try {
      r = correct_kinematic(c.trajectories, cfg.camera, t);
    } catch (const Error& e) {
      std::printf("  seed %d: %s\n", s, e.what());
      continue;
    }
    const auto b = testing::error_stats(c, r.points, false);
    const auto a = testing::error_stats(c, r.points, true);
    double worst = 0, sum_z2 = 0;
    int n_z = 0, covered = 0;
    for (const auto& f : r.frames) {
      const Eigen::Vector3d w = c.frames[static_cast<std::size_t>(f.frame)].omega_sensor;
      worst = std::max(worst, (f.omega - w).norm() / w.norm());
      const Eigen::Vector3d e = f.omega - w;
      bool in = true;
      for (int k = 0; k < 3; ++k) {
        if (!(f.omega_sigma[k] > 0)) continue;
        const double z = e[k] / f.omega_sigma[k];
        sum_z2 += z * z;
        ++n_z;
        in = in && std::abs(z) <= 3;
      }
      covered += in ? 1 : 0;
    }
    if (n_z > 0) row.rate_normalised.add(std::sqrt(sum_z2 / n_z));
    if (!r.frames.empty())
      row.rate_covered.add(static_cast<double>(covered) / static_cast<double>(r.frames.size()));
    row.before_along.add(b.rms_along);
    row.before_across.add(b.rms_across);
    row.after_along.add(a.rms_along);
    row.after_across.add(a.rms_across);
    row.rate.add(100 * worst);
    row.normalised.add(a.rms_normalised);
    row.misfit.add(r.summary.misfit_frames);
    row.trajectories.add(static_cast<double>(c.trajectories.size()));
    row.order.add(r.summary.rate_order);
    row.chi2.add(r.summary.chi2_per_dof);
  }
}

void header() {
  std::printf(
      "| case | traj. | before along / across (px) | after along / across (px) | "
      "worst rate err (%%) | rate err/σ | rate ≤ 3σ | err/σ | χ²/dof | order | misfit frames |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
}

void print(const std::string& name, const Row& r) {
  std::printf("| %s | %s | %s / %s | %s / %s | %s | %s | %s | %s | %s | %s | %s |\n", name.c_str(),
              r.trajectories.str("%.1f").c_str(), r.before_along.str().c_str(),
              r.before_across.str().c_str(), r.after_along.str().c_str(),
              r.after_across.str().c_str(), r.rate.str("%.3f").c_str(),
              r.rate_normalised.str("%.2f").c_str(), r.rate_covered.str("%.2f").c_str(),
              r.normalised.str("%.2f").c_str(), r.chi2.str("%.2f").c_str(),
              r.order.str("%.1f").c_str(), r.misfit.str("%.1f").c_str());
  std::fflush(stdout);
}

}  // namespace
}  // namespace startrail

int main(int argc, char** argv) {
  using namespace startrail;
  std::string what = "all";
  int seeds = 20;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) {
      seeds = std::atoi(argv[++i]);
    } else if (argv[i][0] != '-') {
      what = argv[i];
    } else {
      std::fprintf(stderr, "usage: kinematic_experiment [paper|slew|jitter|all] [--seeds N]\n");
      return 2;
    }
  }
  std::printf("seeds: %d (mean ± sd over seeds)\n\n", seeds);
  header();
  if (what == "paper" || what == "all") {
    Row r;
    ScenarioConfig cfg = scenario_preset("paper");
    run(cfg, seeds, r);
    print("paper preset, 240 frames, 5 dB", r);
    // Ablation: without stellar aberration (the satellite's velocity turns with the orbit, so
    // the apparent star field turns at ω + (aberration's rate), not rigidly at ω).
    Row rn;
    cfg.imaging.aberration = false;
    run(cfg, seeds, rn);
    print("paper preset, 240 frames, 5 dB, no aberration", rn);
  }
  if (what == "slew" || what == "all") {
    for (double rate : {0.5, 1.0, 3.0})
      for (double lt : {0.0, 20e-6}) {
        Row r;
        run(testing::slew_scenario(rate, lt), seeds, r);
        print(fmt::format("slew {} °/s, {}, σ 0.05 px", rate, lt > 0 ? "rolling 20 µs" : "global"),
              r);
      }
    // Ablation: the same data fitted without modelling the exposure and the rolling shutter.
    for (double rate : {1.0, 3.0}) {
      Row r;
      run(testing::slew_scenario(rate, 20e-6), seeds, r, false);
      print(fmt::format("slew {} °/s, rolling 20 µs, exposure NOT modelled", rate), r);
    }
  }
  if (what == "jitter" || what == "all") {
    for (double arcsec : {1.0, 3.0, 10.0})
      for (double hz : {1.0, 5.0, 20.0}) {
        Row r;
        ScenarioConfig cfg = scenario_preset("paper");
        cfg.attitude.jitter_rad = arcsec * kArcsecToRad;
        cfg.attitude.jitter_frequency_hz = hz;
        run(cfg, seeds, r);
        print(fmt::format("paper + jitter {}″ RMS/axis at {} Hz", arcsec, hz), r);
      }
  }
  return 0;
}
