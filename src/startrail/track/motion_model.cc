#include "startrail/track/motion_model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

namespace startrail {
namespace {

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return m;
}

}  // namespace

namespace {

// Least-squares polynomial of C coefficients (fixed size: no heap allocation per call).
template <int C>
MotionPrediction fit_predict(const std::vector<const StarPoint*>& points, int first, int n,
                             double t, double inv, double noise_floor_px) {
  using Mat = Eigen::Matrix<double, C, C>;
  using Vec = Eigen::Matrix<double, C, 1>;
  const StarPoint& last = *points.back();
  Mat ata = Mat::Zero();
  Eigen::Matrix<double, C, 2> atb = Eigen::Matrix<double, C, 2>::Zero();
  auto basis = [&](double tau) {
    Vec phi;
    double pw = 1;
    for (int c = 0; c < C; ++c, pw *= tau) phi(c) = pw;
    return phi;
  };
  for (int i = 0; i < n; ++i) {
    const StarPoint& p = *points[static_cast<std::size_t>(first + i)];
    const Vec phi = basis((p.time_s - last.time_s) * inv);
    ata.noalias() += phi * phi.transpose();
    atb.col(0) += phi * p.x;
    atb.col(1) += phi * p.y;
  }
  const Eigen::LDLT<Mat> ldlt(ata);
  const Eigen::Matrix<double, C, 2> coef = ldlt.solve(atb);
  const Vec phi_star = basis((t - last.time_s) * inv);
  MotionPrediction out;
  out.position = coef.transpose() * phi_star;
  out.degree = C - 1;
  const double h = phi_star.dot(ldlt.solve(phi_star));
  double sigma = noise_floor_px;
  const int dof = n - C;
  if (dof > 0) {
    double ss = 0;
    for (int i = 0; i < n; ++i) {
      const StarPoint& p = *points[static_cast<std::size_t>(first + i)];
      const Eigen::Vector2d fit = coef.transpose() * basis((p.time_s - last.time_s) * inv);
      ss += (fit - Eigen::Vector2d(p.x, p.y)).squaredNorm();
    }
    sigma = std::max(sigma, std::sqrt(ss / (2.0 * dof)));
  }
  out.sigma_px = sigma * std::sqrt(1.0 + h);
  return out;
}

// Constant velocity in closed form (the common case; the generic fit is 3× slower).
MotionPrediction fit_line(const std::vector<const StarPoint*>& points, int first, int n, double t,
                          double inv, double noise_floor_px) {
  const StarPoint& last = *points.back();
  double st = 0, stt = 0, sx = 0, sy = 0, stx = 0, sty = 0;
  for (int i = 0; i < n; ++i) {
    const StarPoint& p = *points[static_cast<std::size_t>(first + i)];
    const double tau = (p.time_s - last.time_s) * inv;
    st += tau;
    stt += tau * tau;
    sx += p.x;
    sy += p.y;
    stx += tau * p.x;
    sty += tau * p.y;
  }
  const double nn = n, det = nn * stt - st * st;
  const double bx = (nn * stx - st * sx) / det, by = (nn * sty - st * sy) / det;
  const double ax = (sx - bx * st) / nn, ay = (sy - by * st) / nn;
  const double ts = (t - last.time_s) * inv;
  MotionPrediction out;
  out.position = {ax + bx * ts, ay + by * ts};
  out.degree = 1;
  const double h = (stt - 2 * st * ts + nn * ts * ts) / det;
  double sigma = noise_floor_px;
  if (n > 2) {
    double ss = 0;
    for (int i = 0; i < n; ++i) {
      const StarPoint& p = *points[static_cast<std::size_t>(first + i)];
      const double tau = (p.time_s - last.time_s) * inv;
      const double ex = p.x - ax - bx * tau, ey = p.y - ay - by * tau;
      ss += ex * ex + ey * ey;
    }
    sigma = std::max(sigma, std::sqrt(ss / (2.0 * (n - 2))));
  }
  out.sigma_px = sigma * std::sqrt(1.0 + h);
  return out;
}

}  // namespace

MotionPrediction predict_track_motion(const std::vector<const StarPoint*>& points, double t,
                                      int window, int max_degree, double noise_floor_px) {
  MotionPrediction out;
  const int n_all = static_cast<int>(points.size());
  if (n_all == 0) return out;
  const int n = std::min(n_all, std::max(1, window));
  const StarPoint& last = *points.back();
  out.position = {last.x, last.y};
  out.sigma_px = noise_floor_px * std::sqrt(2.0);
  if (n == 1) return out;
  // Degree d needs d + 2 points to leave one residual degree of freedom; two points still
  // give a constant velocity (noise from the floor only).
  const int d = std::clamp(std::min(max_degree, n - 2), 1, 2);
  // Time relative to the last point, in units of the mean step, for conditioning.
  const int first = n_all - n;
  const double scale = (last.time_s - points[static_cast<std::size_t>(first)]->time_s) / (n - 1);
  const double inv = scale > 0 ? 1.0 / scale : 1.0;
  return d == 1 ? fit_line(points, first, n, t, inv, noise_floor_px)
                : fit_predict<3>(points, first, n, t, inv, noise_floor_px);
}

GlobalMotion fit_global_motion(const std::vector<MotionSample>& samples, double min_resid_px_s) {
  GlobalMotion g;
  if (samples.empty()) return g;
  std::vector<char> inlier(samples.size(), 1);
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  for (const auto& s : samples) center += s.position;
  center /= static_cast<double>(samples.size());
  g.center = center;
  // Spatial scale for conditioning the affine fit.
  double spread = 0;
  for (const auto& s : samples) spread += (s.position - center).squaredNorm();
  spread = std::sqrt(spread / static_cast<double>(samples.size()));
  const bool affine_possible = samples.size() >= 6 && spread > 1.0;
  for (int round = 0; round < 4; ++round) {
    std::vector<std::size_t> use;
    for (std::size_t i = 0; i < samples.size(); ++i)
      if (inlier[i]) use.push_back(i);
    if (use.empty()) return GlobalMotion{};
    if (affine_possible && use.size() >= 6) {
      Eigen::MatrixXd a(static_cast<Eigen::Index>(use.size()), 3);
      Eigen::MatrixXd b(static_cast<Eigen::Index>(use.size()), 2);
      for (std::size_t k = 0; k < use.size(); ++k) {
        const auto& s = samples[use[k]];
        const Eigen::Vector2d d = (s.position - center) / spread;
        const auto r = static_cast<Eigen::Index>(k);
        a(r, 0) = 1;
        a(r, 1) = d.x();
        a(r, 2) = d.y();
        b.row(r) = s.velocity.transpose();
      }
      const Eigen::MatrixXd coef = a.colPivHouseholderQr().solve(b);  // 3 × 2
      g.velocity = coef.row(0).transpose();
      g.jacobian.col(0) = coef.row(1).transpose() / spread;
      g.jacobian.col(1) = coef.row(2).transpose() / spread;
    } else {
      std::vector<double> vx, vy;
      for (std::size_t i : use) {
        vx.push_back(samples[i].velocity.x());
        vy.push_back(samples[i].velocity.y());
      }
      g.velocity = {median_of(vx), median_of(vy)};
      g.jacobian.setZero();
    }
    // Residuals of all samples against the current fit.
    std::vector<double> res(samples.size());
    std::vector<double> res_in;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      res[i] = (samples[i].velocity - g.velocity_at(samples[i].position)).norm();
      if (inlier[i]) res_in.push_back(res[i]);
    }
    const double thr = std::max(3.0 * 1.4826 * median_of(res_in), min_resid_px_s);
    bool changed = false;
    double ss = 0;
    int count = 0;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const char now = res[i] <= thr ? 1 : 0;
      if (now != inlier[i]) changed = true;
      inlier[i] = now;
      if (now) {
        ss += res[i] * res[i];
        ++count;
      }
    }
    g.samples = count;
    g.rms_px_s = count > 0 ? std::sqrt(ss / count) : 0;
    g.valid = count > 0;
    if (!changed) break;
  }
  return g;
}

std::optional<Eigen::Vector2d> vote_translation(const std::vector<Eigen::Vector2d>& from,
                                                const std::vector<Eigen::Vector2d>& to,
                                                double max_step_px, double cell_px, int min_votes) {
  if (from.empty() || to.empty() || !(cell_px > 0) || !(max_step_px > 0)) return std::nullopt;
  auto key = [](long long cx, long long cy) {
    return static_cast<std::uint64_t>((cx + (1LL << 30)) << 32) ^
           static_cast<std::uint64_t>(cy + (1LL << 30));
  };
  std::unordered_map<std::uint64_t, int> hist;
  const double max2 = max_step_px * max_step_px;
  std::vector<Eigen::Vector2d> steps;
  for (const auto& p : from)
    for (const auto& q : to) {
      const Eigen::Vector2d d = q - p;
      if (d.squaredNorm() > max2) continue;
      steps.push_back(d);
      ++hist[key(static_cast<long long>(std::floor(d.x() / cell_px)),
                 static_cast<long long>(std::floor(d.y() / cell_px)))];
    }
  if (steps.empty()) return std::nullopt;
  int best = 0;
  long long bx = 0, by = 0;
  // Deterministic: scan the steps (input order), not the hash map.
  for (const auto& d : steps) {
    const auto cx = static_cast<long long>(std::floor(d.x() / cell_px));
    const auto cy = static_cast<long long>(std::floor(d.y() / cell_px));
    int sum = 0;
    for (long long i = -1; i <= 1; ++i)
      for (long long j = -1; j <= 1; ++j) {
        auto it = hist.find(key(cx + i, cy + j));
        if (it != hist.end()) sum += it->second;
      }
    if (sum > best) {
      best = sum;
      bx = cx;
      by = cy;
    }
  }
  if (best < min_votes) return std::nullopt;
  std::vector<double> sx, sy;
  const double lo_x = static_cast<double>(bx - 1) * cell_px,
               hi_x = static_cast<double>(bx + 2) * cell_px;
  const double lo_y = static_cast<double>(by - 1) * cell_px,
               hi_y = static_cast<double>(by + 2) * cell_px;
  for (const auto& d : steps)
    if (d.x() >= lo_x && d.x() < hi_x && d.y() >= lo_y && d.y() < hi_y) {
      sx.push_back(d.x());
      sy.push_back(d.y());
    }
  return Eigen::Vector2d(median_of(sx), median_of(sy));
}

}  // namespace startrail
