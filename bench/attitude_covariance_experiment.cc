// The attitude covariance against the real chain's error, over many seeds (a program, not a
// test; the test is attitude_comparison_test.cc on one short data set):
//   attitude_covariance_experiment [paper|smeared] [--seeds N] [--frames F] [--first-seed S]
//                                  [--no-reject]  (keep the stars of > 5 σ residual)
// Per seed: simulate the scenario (rendered frames), extract (matched filter + centre of
// gravity, the extractor's σ), identify (solve_sequence) and re-estimate every identified
// frame with QUEST weighted by the extracted σ (experiment/attitude_comparison.h: edge
// points and unresolved catalog pairs left out), then grade against the true attitude.
// Prints per seed and as mean ± standard deviation over the seeds: the RMS error
// cross-boresight and roll (arcsec), the RMS σ of the a-priori covariance (from the
// extractor's σ) and of the a-posteriori one (scaled by each frame's reduced χ²), their
// ratios measured / predicted, and the mean χ²/ν; then the same ratios pooled over all frames.
//   paper    the `paper` preset (smear ≤ 0.2 px)
//   smeared  the same sensor with an extra slew of 2°/s about body (0.8, 0.5, 0.33): streaks
//            of ≈ 10 px per 0.1 s exposure
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "startrail/core/error.h"
#include "startrail/experiment/attitude_comparison.h"
#include "startrail/experiment/chain.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

struct Stat {
  std::vector<double> v;
  void add(double x) {
    if (std::isfinite(x)) v.push_back(x);
  }
  double mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / static_cast<double>(v.size());
  }
  double sd() const {
    if (v.size() < 2) return 0;
    const double m = mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / static_cast<double>(v.size() - 1));
  }
  std::string str(int digits = 3) const {
    return fmt::format("{:.{}f} ± {:.{}f}", mean(), digits, sd(), digits);
  }
};

ScenarioConfig scenario(const std::string& name) {
  ScenarioConfig c = scenario_preset("paper");
  if (name == "smeared") {
    c.name = "paper+slew2";
    c.attitude.slew_rate_body = Eigen::Vector3d(0.8, 0.5, 0.33).normalized() * 2.0 * kDegToRad;
  } else if (name != "paper") {
    throw Error("scenario must be paper or smeared, got " + name);
  }
  return c;
}

int run(int argc, char** argv) {
  std::string name = "paper";
  int seeds = 20, frames = 300;
  unsigned first = 1;
  bool reject = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seeds" && i + 1 < argc)
      seeds = std::atoi(argv[++i]);
    else if (a == "--frames" && i + 1 < argc)
      frames = std::atoi(argv[++i]);
    else if (a == "--first-seed" && i + 1 < argc)
      first = static_cast<unsigned>(std::atoi(argv[++i]));
    else if (a == "--no-reject")
      reject = false;
    else if (a[0] != '-')
      name = a;
    else
      throw Error(
          "usage: attitude_covariance_experiment [paper|smeared] [--seeds N] "
          "[--frames F] [--first-seed S]");
  }
  AttitudeComparisonOptions options;
  if (!reject) options.reject_sigma = 0;
  AttitudeDatabaseCache cache(options);
  Stat rejected, cross, roll, pc, pr, qc, qr, rc, rr, rqc, rqr, chi2, solved, matched, dropped;
  double pooled[6] = {0, 0, 0, 0, 0, 0};  // Σ cross², roll², σc², σr², σc_post², σr_post²
  long long pooled_n = 0, total_frames = 0;
  std::printf("%s: %d seeds × %d frames\n", name.c_str(), seeds, frames);
  std::printf("%5s %7s %6s | %7s %7s %6s %6s | %7s %7s %6s %6s | %6s\n", "seed", "solved", "stars",
              "crossRMS", "pred", "ratio", "post", "rollRMS", "pred", "ratio", "post", "chi2/v");
  for (int k = 0; k < seeds; ++k) {
    ScenarioConfig c = scenario(name);
    c.seed = c.attitude.seed = first + static_cast<unsigned>(k);
    c.imaging.frames = frames;
    const ChainResult chain = run_chain(c);
    const DatasetAttitude a = compare_attitude(chain, {}, cache.for_scenario(c), options);
    const AttitudeVariant& v = *a.variant(kUncorrectedVariant);
    const AttitudeEvaluation& e = v.evaluation;
    total_frames += frames;
    cross.add(e.cross.rms);
    roll.add(e.roll.rms);
    pc.add(e.predicted_cross_rms);
    pr.add(e.predicted_roll_rms);
    qc.add(v.posterior_cross_rms_arcsec);
    qr.add(v.posterior_roll_rms_arcsec);
    rc.add(e.cross.rms / e.predicted_cross_rms);
    rr.add(e.roll.rms / e.predicted_roll_rms);
    rqc.add(e.cross.rms / v.posterior_cross_rms_arcsec);
    rqr.add(e.roll.rms / v.posterior_roll_rms_arcsec);
    chi2.add(v.reduced_chi2_mean);
    solved.add(e.fraction_solved);
    matched.add(v.frames.empty()
                    ? NAN
                    : static_cast<double>(v.stars) / static_cast<double>(v.frames.size()));
    dropped.add(a.stars_dropped_unresolved + a.stars_dropped_blended);
    rejected.add(a.stars_rejected);
    const double n = e.solved;
    pooled[0] += n * e.cross.rms * e.cross.rms;
    pooled[1] += n * e.roll.rms * e.roll.rms;
    pooled[2] += n * e.predicted_cross_rms * e.predicted_cross_rms;
    pooled[3] += n * e.predicted_roll_rms * e.predicted_roll_rms;
    pooled[4] += n * v.posterior_cross_rms_arcsec * v.posterior_cross_rms_arcsec;
    pooled[5] += n * v.posterior_roll_rms_arcsec * v.posterior_roll_rms_arcsec;
    pooled_n += e.solved;
    std::printf("%5llu %7.4f %6.1f | %7.3f %7.3f %6.3f %6.3f | %7.3f %7.3f %6.3f %6.3f | %6.3f\n",
                static_cast<unsigned long long>(c.seed), e.fraction_solved, matched.v.back(),
                e.cross.rms, e.predicted_cross_rms, rc.v.back(), rqc.v.back(), e.roll.rms,
                e.predicted_roll_rms, rr.v.back(), rqr.v.back(), v.reduced_chi2_mean);
    std::fflush(stdout);
  }
  std::printf("\nover %d seeds (%lld frames, %lld solved), mean ± std over seeds:\n", seeds,
              total_frames, pooled_n);
  std::printf(
      "  fraction solved %s, matched stars per frame %s, unresolved or blended stars left out "
      "per seed %s\n",
      solved.str(4).c_str(), matched.str(1).c_str(), dropped.str(1).c_str());
  std::printf(
      "  cross-boresight RMS %s″: a-priori σ %s″ (measured/predicted %s), "
      "a-posteriori σ %s″ (%s)\n",
      cross.str().c_str(), pc.str().c_str(), rc.str().c_str(), qc.str().c_str(), rqc.str().c_str());
  std::printf("  roll RMS %s″: a-priori σ %s″ (measured/predicted %s), a-posteriori σ %s″ (%s)\n",
              roll.str().c_str(), pr.str().c_str(), rr.str().c_str(), qr.str().c_str(),
              rqr.str().c_str());
  std::printf("  mean reduced χ² %s\n", chi2.str().c_str());
  std::printf(
      "  pooled over all solved frames, measured/predicted: cross %.3f (a-posteriori "
      "%.3f), roll %.3f (a-posteriori %.3f)\n",
      std::sqrt(pooled[0] / pooled[2]), std::sqrt(pooled[0] / pooled[4]),
      std::sqrt(pooled[1] / pooled[3]), std::sqrt(pooled[1] / pooled[5]));
  return 0;
}

}  // namespace
}  // namespace startrail

int main(int argc, char** argv) {
  try {
    return startrail::run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "attitude_covariance_experiment: %s\n", e.what());
    return 1;
  }
}
