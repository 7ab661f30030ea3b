#include "startrail/attitude/attitude_metrics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "startrail/core/csv.h"
#include "startrail/core/error.h"
#include "startrail/geometry/rotation.h"

namespace startrail {
namespace {

ErrorStats stats_of(std::vector<double> v) {
  ErrorStats s;
  if (v.empty()) return s;
  double sum = 0, sum2 = 0;
  for (double& x : v) {
    x = std::abs(x);
    sum += x;
    sum2 += x * x;
  }
  std::sort(v.begin(), v.end());
  const double n = static_cast<double>(v.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sum2 / n);
  s.p95 = v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * n)) - 1)];
  s.max = v.back();
  return s;
}

}  // namespace

std::vector<TruthAttitude> read_truth_attitudes(const std::filesystem::path& path) {
  CsvTable t = CsvTable::read(path);
  const std::size_t cf = t.column("frame");
  const std::size_t cq[4] = {t.column("q0"), t.column("q1"), t.column("q2"), t.column("q3")};
  std::vector<TruthAttitude> out;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    TruthAttitude a;
    a.frame = static_cast<int>(t.integer(r, cf));
    a.q = Eigen::Quaterniond(t.number(r, cq[0]), t.number(r, cq[1]), t.number(r, cq[2]),
                             t.number(r, cq[3]));
    if (std::abs(a.q.norm() - 1) > 1e-3)
      throw Error(
          fmt::format("{}:{}: quaternion is not a unit quaternion", t.source(), t.line_of(r)));
    a.q.normalize();
    out.push_back(a);
  }
  return out;
}

AttitudeEvaluation evaluate_attitude(const std::vector<AttitudeRecord>& estimates,
                                     const std::vector<TruthAttitude>& truth) {
  AttitudeEvaluation ev;
  std::map<int, Eigen::Quaterniond> by_frame;
  for (const auto& t : truth) by_frame[t.frame] = t.q;
  ev.truth_frames = static_cast<int>(by_frame.size());
  std::vector<double> total, cross, roll;
  double pc2 = 0, pr2 = 0, qc2 = 0, qr2 = 0;
  for (const auto& e : estimates) {
    if (!e.solved) continue;
    auto it = by_frame.find(e.frame);
    if (it == by_frame.end()) {
      ++ev.solved_not_in_truth;
      continue;
    }
    ++ev.solved;
    Eigen::Quaterniond qe = e.q;
    const Eigen::Quaterniond& qt = it->second;
    if (qe.coeffs().dot(qt.coeffs()) < 0) qe.coeffs() *= -1;
    ev.mean_abs_q[0] += std::abs(qe.w() - qt.w());
    ev.mean_abs_q[1] += std::abs(qe.x() - qt.x());
    ev.mean_abs_q[2] += std::abs(qe.y() - qt.y());
    ev.mean_abs_q[3] += std::abs(qe.z() - qt.z());
    AttitudeError err = attitude_error(qe, qt);
    if (err.total_arcsec > 3600) ++ev.worse_than_1_deg;
    total.push_back(err.total_arcsec);
    cross.push_back(err.cross_boresight_arcsec);
    roll.push_back(err.roll_arcsec);
    pc2 += e.sigma_cross_arcsec * e.sigma_cross_arcsec;
    pr2 += e.sigma_roll_arcsec * e.sigma_roll_arcsec;
    qc2 += e.sigma_cross_post_arcsec * e.sigma_cross_post_arcsec;
    qr2 += e.sigma_roll_post_arcsec * e.sigma_roll_post_arcsec;
  }
  if (ev.solved > 0) {
    for (double& m : ev.mean_abs_q) m /= ev.solved;
    ev.predicted_cross_rms = std::sqrt(pc2 / ev.solved);
    ev.predicted_roll_rms = std::sqrt(pr2 / ev.solved);
    ev.posterior_cross_rms = std::sqrt(qc2 / ev.solved);
    ev.posterior_roll_rms = std::sqrt(qr2 / ev.solved);
  }
  ev.fraction_solved = ev.truth_frames > 0 ? static_cast<double>(ev.solved) / ev.truth_frames : 0;
  ev.total = stats_of(total);
  ev.cross = stats_of(cross);
  ev.roll = stats_of(roll);
  return ev;
}

std::string AttitudeEvaluation::to_text() const {
  std::string s = fmt::format("frames {} in the truth, {} solved ({:.2f} %)", truth_frames, solved,
                              100 * fraction_solved);
  if (solved_not_in_truth > 0)
    s += fmt::format(", {} solved frames not in the truth", solved_not_in_truth);
  s += fmt::format(
      "\nmean |error| per quaternion component (paper Table 7): q0 {:.3e}  q1 {:.3e}  q2 {:.3e}  "
      "q3 {:.3e}\n",
      mean_abs_q[0], mean_abs_q[1], mean_abs_q[2], mean_abs_q[3]);
  s += "error, arcsec        mean       RMS       p95       max\n";
  auto row = [&](const char* name, const ErrorStats& e) {
    s += fmt::format("{:<16}{:>10.3f}{:>10.3f}{:>10.3f}{:>10.3f}\n", name, e.mean, e.rms, e.p95,
                     e.max);
  };
  row("total", total);
  row("cross-boresight", cross);
  row("roll", roll);
  s += fmt::format(
      "predicted RMS (covariance): cross-boresight {:.3f}, roll {:.3f}; measured / predicted "
      "{:.2f}, {:.2f}\n",
      predicted_cross_rms, predicted_roll_rms,
      predicted_cross_rms > 0 ? cross.rms / predicted_cross_rms : 0.0,
      predicted_roll_rms > 0 ? roll.rms / predicted_roll_rms : 0.0);
  if (posterior_cross_rms > 0)
    s += fmt::format(
        "predicted RMS (a-posteriori, scaled by the fits' chi2): cross-boresight {:.3f}, roll "
        "{:.3f}; measured / predicted {:.2f}, {:.2f}\n",
        posterior_cross_rms, posterior_roll_rms, cross.rms / posterior_cross_rms,
        posterior_roll_rms > 0 ? roll.rms / posterior_roll_rms : 0.0);
  s += fmt::format("solved frames more than 1 deg off (wrong answers): {}\n", worse_than_1_deg);
  return s;
}

std::string AttitudeEvaluation::to_json() const {
  auto st = [](const ErrorStats& e) {
    return nlohmann::json{{"mean", e.mean}, {"rms", e.rms}, {"p95", e.p95}, {"max", e.max}};
  };
  nlohmann::json j = {{"format", "startrail.attitude_evaluation"},
                      {"version", 1},
                      {"truth_frames", truth_frames},
                      {"solved", solved},
                      {"fraction_solved", fraction_solved},
                      {"mean_abs_q", {mean_abs_q[0], mean_abs_q[1], mean_abs_q[2], mean_abs_q[3]}},
                      {"total_arcsec", st(total)},
                      {"cross_boresight_arcsec", st(cross)},
                      {"roll_arcsec", st(roll)},
                      {"predicted_cross_rms_arcsec", predicted_cross_rms},
                      {"predicted_roll_rms_arcsec", predicted_roll_rms},
                      {"posterior_cross_rms_arcsec", posterior_cross_rms},
                      {"posterior_roll_rms_arcsec", posterior_roll_rms},
                      {"wrong_over_1deg", worse_than_1_deg}};
  return j.dump();
}

}  // namespace startrail
