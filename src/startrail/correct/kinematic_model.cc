#include "startrail/correct/kinematic_model.h"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <unordered_map>

#include "startrail/core/error.h"
#include "startrail/solver/least_squares.h"

namespace startrail {
namespace {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;
using Vec2 = Eigen::Vector2d;
using Mat23 = Eigen::Matrix<double, 2, 3>;
using Mat24 = Eigen::Matrix<double, 2, 4>;

constexpr int kMaxOrder = 6;
constexpr int kIntrinsics = 4;  // f (px), cx, cy, k1
// Jacobian of a 2-D residual with respect to the window-wide parameters (no heap).
using GlobalJac =
    Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor, 2, 3 * kMaxOrder + kIntrinsics>;
// Covariance / normal-matrix blocks of the window-wide parameters (no heap).
using GlobalCov = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0,
                                3 * kMaxOrder + kIntrinsics, 3 * kMaxOrder + kIntrinsics>;
using GlobalBy2 = Eigen::Matrix<double, Eigen::Dynamic, 2, 0, 3 * kMaxOrder + kIntrinsics, 2>;
using GlobalVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3 * kMaxOrder + kIntrinsics, 1>;

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Exp of a rotation vector (active rotation by |x| about x) and its left Jacobian:
// Exp(x + δ) ≈ Exp(J_l(x) δ) Exp(x).
void exp_and_left_jacobian(const Vec3& x, Mat3& r, Mat3* jl) {
  const double t2 = x.squaredNorm();
  const Mat3 k = skew(x);
  const Mat3 k2 = k * k;
  double a, b, c;  // sin t / t, (1 − cos t)/t², (t − sin t)/t³
  if (t2 < 1e-8) {
    a = 1 - t2 / 6;
    b = 0.5 - t2 / 24;
    c = 1.0 / 6 - t2 / 120;
  } else {
    const double t = std::sqrt(t2);
    a = std::sin(t) / t;
    b = (1 - std::cos(t)) / t2;
    c = (t - std::sin(t)) / (t2 * t);
  }
  r = Mat3::Identity() + a * k + b * k2;
  if (jl) *jl = Mat3::Identity() + b * k + c * k2;
}

Vec3 log_so3(const Mat3& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

// Camera parameters the fit may refine; the rest are fixed.
struct Lens {
  double f = 0, cx = 0, cy = 0, k1 = 0, k2 = 0, k3 = 0, p1 = 0, p2 = 0;
  static Lens from(const CameraModel& c) {
    return {c.focal_px(), c.principal_x(), c.principal_y(), c.k1, c.k2, c.k3, c.p1, c.p2};
  }
};

// Pinhole + Brown–Conrady (as CameraModel::project_to_pixel) with Jacobians with respect to
// the sensor-frame direction v and to (f, cx, cy, k1).
bool project(const Lens& l, const Vec3& v, Vec2& p, Mat23* jv, Mat24* ji) {
  if (!(v.z() > 0)) return false;
  const double iz = 1.0 / v.z();
  const double u = v.x() * iz, w = v.y() * iz;
  const double r2 = u * u + w * w;
  const double radial = 1 + r2 * (l.k1 + r2 * (l.k2 + r2 * l.k3));
  const double ud = u * radial + 2 * l.p1 * u * w + l.p2 * (r2 + 2 * u * u);
  const double wd = w * radial + l.p1 * (r2 + 2 * w * w) + 2 * l.p2 * u * w;
  p = Vec2(l.cx + l.f * ud, l.cy + l.f * wd);
  if (jv) {
    const double dr = l.k1 + r2 * (2 * l.k2 + 3 * l.k3 * r2);  // d radial / d r²
    Eigen::Matrix2d d;
    d(0, 0) = radial + 2 * u * u * dr + 2 * l.p1 * w + 6 * l.p2 * u;
    d(0, 1) = 2 * u * w * dr + 2 * l.p1 * u + 2 * l.p2 * w;
    d(1, 0) = 2 * u * w * dr + 2 * l.p1 * u + 2 * l.p2 * w;
    d(1, 1) = radial + 2 * w * w * dr + 6 * l.p1 * w + 2 * l.p2 * u;
    Mat23 n;
    n << iz, 0, -u * iz, 0, iz, -w * iz;
    *jv = l.f * d * n;
  }
  if (ji) {
    *ji << ud, 1, 0, l.f * u * r2, wd, 0, 1, l.f * w * r2;
  }
  return true;
}

// Gauss–Legendre nodes on [−½, ½] (fractions of the exposure) and weights summing to 1.
void exposure_nodes(int subintervals, bool single, std::vector<double>& s, std::vector<double>& w) {
  s.clear();
  w.clear();
  if (single) {
    s.push_back(0);
    w.push_back(1);
    return;
  }
  const double g = std::sqrt(0.6);
  const double gx[3] = {-g, 0, g};
  const double gw[3] = {5.0 / 18, 8.0 / 18, 5.0 / 18};
  for (int k = 0; k < subintervals; ++k) {
    const double mid = -0.5 + (k + 0.5) / subintervals;
    for (int i = 0; i < 3; ++i) {
      s.push_back(mid + 0.5 * gx[i] / subintervals);
      w.push_back(gw[i] / subintervals);
    }
  }
}

// ---------------------------------------------------------------------------------------
// One window's fit.

struct Obs {
  int star = 0;           // index into the window's stars
  int frame = 0;          // index into the window's frames
  Vec2 xy;                // measured centroid, px
  double sigma = 1;       // px per axis
  double delay = 0;       // rolling-shutter delay, s
  std::size_t node0 = 0;  // first exposure node
};

struct Star {
  int id = 0;
  // direction = u0 + a e1 + b e2 (projection ignores the length)
  Vec3 u0 = Vec3::UnitZ(), e1 = Vec3::UnitX(), e2 = Vec3::UnitY();
  double ab[2] = {0, 0};
};

struct Node {
  double tau = 0;                                    // scaled time of the node
  Mat3 r = Mat3::Identity(), jl = Mat3::Identity();  // R(t) and J_l(−φ(t))
};

Node node_at(double tau) {
  Node n;
  n.tau = tau;
  return n;
}

struct Model {
  Lens lens;
  double t_c = 0, h = 1;
  int order = 1;                                  // active polynomial order
  int max_order = 1;                              // size of the coefficient block: 3·max_order
  std::array<double, 3 * kMaxOrder> c{};          // c_k = (c[3k], c[3k+1], c[3k+2]), rad
  double intrinsics[kIntrinsics] = {0, 0, 0, 0};  // f, cx, cy, k1 when refined
  bool refine = false;
  std::vector<Node> nodes;
  std::vector<double> node_weight;  // per node within an exposure (repeating pattern)
  int nodes_per_exposure = 1;

  Lens current_lens() const {
    if (!refine) return lens;
    Lens l = lens;
    l.f = intrinsics[0];
    l.cx = intrinsics[1];
    l.cy = intrinsics[2];
    l.k1 = intrinsics[3];
    return l;
  }
  Vec3 phi(double tau) const {
    Vec3 p = Vec3::Zero();
    double tk = 1;
    for (int k = 0; k < order; ++k) {
      tk *= tau;
      p += tk * Vec3(c[3 * k], c[3 * k + 1], c[3 * k + 2]);
    }
    return p;
  }
  Vec3 phi_dot(double tau) const {  // dφ/dt, rad/s
    Vec3 p = Vec3::Zero();
    double tk = 1;
    for (int k = 0; k < order; ++k) {
      p += (k + 1) * tk * Vec3(c[3 * k], c[3 * k + 1], c[3 * k + 2]);
      tk *= tau;
    }
    return p / h;
  }
  double tau_of(double t) const { return (t - t_c) / h; }
  Mat3 rotation(double t) const {
    Mat3 r;
    exp_and_left_jacobian(-phi(tau_of(t)), r, nullptr);
    return r;
  }
  Vec3 omega(double t) const {
    Mat3 r, jl;
    exp_and_left_jacobian(-phi(tau_of(t)), r, &jl);
    return jl * phi_dot(tau_of(t));
  }
  void update_nodes() {
    for (Node& n : nodes) exp_and_left_jacobian(-phi(n.tau), n.r, &n.jl);
  }
};

class NodeCallback : public least_squares::EvaluationCallback {
 public:
  explicit NodeCallback(Model& m) : m_(m) {}
  void prepare_for_evaluation(bool, bool new_evaluation_point) override {
    if (new_evaluation_point) m_.update_nodes();
  }

 private:
  Model& m_;
};

// Prediction of one observation's exposure-averaged centroid with Jacobians with respect to
// the active coefficients (2 × 3·order, column-major blocks of 3), the direction (2 × 2)
// and the intrinsics (2 × 4).
bool predict(const Model& m, const Star& s, const Obs& o, const double* ab, Vec2& p,
             Eigen::Matrix<double, 2, 3 * kMaxOrder>* jc, Eigen::Matrix2d* jd, Mat24* ji) {
  const Lens l = m.current_lens();
  const Vec3 u = s.u0 + ab[0] * s.e1 + ab[1] * s.e2;
  Eigen::Matrix<double, 3, 2> e;
  e.col(0) = s.e1;
  e.col(1) = s.e2;
  p.setZero();
  if (jc) jc->leftCols(3 * m.order).setZero();  // the columns of the active orders only
  if (jd) jd->setZero();
  if (ji) ji->setZero();
  const bool want = jc || jd || ji;
  for (int g = 0; g < m.nodes_per_exposure; ++g) {
    const Node& n = m.nodes[o.node0 + g];
    const double w = m.node_weight[g];
    const Vec3 v = n.r * u;
    Vec2 q;
    Mat23 jv;
    Mat24 jin;
    if (!project(l, v, q, want ? &jv : nullptr, ji ? &jin : nullptr)) return false;
    p += w * q;
    if (jd) *jd += w * jv * n.r * e;
    if (ji) *ji += w * jin;
    if (jc) {
      // δ(R u) = [R u]× J_l(−φ) Σ τ^k δc_k
      const Mat23 base = w * jv * skew(v) * n.jl;
      double tk = 1;
      for (int k = 0; k < m.order; ++k) {
        tk *= n.tau;
        jc->block<2, 3>(0, 3 * k) += tk * base;
      }
    }
  }
  return true;
}

// ρ(s) and ρ'(s) of the robust loss on s = ‖r‖² (as ceres::HuberLoss / ceres::CauchyLoss).
struct Rho {
  double value = 0, slope = 1;
};
Rho robust_rho(KinematicOptions::Loss loss, double scale, double s) {
  const double b = scale * scale;
  switch (loss) {
    case KinematicOptions::Loss::kNone:
      break;
    case KinematicOptions::Loss::kHuber:
      if (s > b) {
        const double r = std::sqrt(s);
        return {2 * scale * r - b, std::max(std::numeric_limits<double>::min(), scale / r)};
      }
      break;
    case KinematicOptions::Loss::kCauchy: {
      const double sum = 1 + s / b;
      return {b * std::log(sum), std::max(std::numeric_limits<double>::min(), 1 / sum)};
    }
  }
  return {s, 1};
}

// All points of one star as one residual block (2 residuals per point and one more). Ceres'
// cost per residual block carries a fixed overhead (evaluation bookkeeping, validity checks,
// one Schur-eliminator row block each) that is larger than a point's own arithmetic; one
// block per star makes a window's problem ~60× smaller in blocks with the same normal
// equations. The robust loss stays per point, as Ceres applies it to a 2-residual block:
// Huber and Cauchy have ρ'' ≤ 0, for which Ceres' corrector scales the residual and its
// Jacobian by √ρ'(s). The last residual √Σ(ρ(s) − ρ'(s)·s) (0 when all points are Huber
// inliers) makes the block's ½‖·‖² exactly ½Σρ(s); its Jacobian row is 0, so the gradient
// and the Gauss–Newton Hessian are Ceres' own, and so are the costs it compares steps by.
class StarCost : public least_squares::CostFunction {
 public:
  StarCost(const Model& m, const Star& s, const std::vector<Obs>& obs, std::vector<int> index,
           const std::vector<char>& active, KinematicOptions::Loss loss, double loss_scale)
      : least_squares::CostFunction(2 * static_cast<int>(index.size()) + 1, block_sizes(m)),
        m_(m),
        s_(s),
        obs_(obs),
        index_(std::move(index)),
        active_(active),
        loss_(loss),
        scale_(loss_scale) {}
  // The rate coefficients, the star's direction (2) and, when refined, the intrinsics.
  static std::vector<int> block_sizes(const Model& m) {
    std::vector<int> sizes{3 * m.max_order, 2};
    if (m.refine) sizes.push_back(kIntrinsics);
    return sizes;
  }
  bool evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* ab = parameters[1];
    const bool want = jacobians != nullptr;
    const int nc = 3 * m_.max_order, na = 3 * m_.order;
    const std::size_t n = index_.size();
    double* jcoef = want ? jacobians[0] : nullptr;
    double* jdir = want ? jacobians[1] : nullptr;
    double* jint = want && m_.refine ? jacobians[2] : nullptr;
    Eigen::Matrix<double, 2, 3 * kMaxOrder> jc;
    Eigen::Matrix2d jd;
    Mat24 ji;
    double excess = 0;  // Σ ρ(s) − ρ'(s)·s
    for (std::size_t i = 0; i < n; ++i) {
      const int k = index_[i];
      double* res = residuals + 2 * i;
      double* jc_row = jcoef ? jcoef + 2 * i * static_cast<std::size_t>(nc) : nullptr;
      double* jd_row = jdir ? jdir + 4 * i : nullptr;
      double* ji_row = jint ? jint + 2 * i * static_cast<std::size_t>(kIntrinsics) : nullptr;
      if (!active_[static_cast<std::size_t>(k)]) {  // a rejected outlier: no contribution
        res[0] = res[1] = 0;
        if (jc_row) std::fill(jc_row, jc_row + 2 * nc, 0.0);
        if (jd_row) std::fill(jd_row, jd_row + 4, 0.0);
        if (ji_row) std::fill(ji_row, ji_row + 2 * kIntrinsics, 0.0);
        continue;
      }
      const Obs& o = obs_[static_cast<std::size_t>(k)];
      Vec2 p;
      if (!predict(m_, s_, o, ab, p, want ? &jc : nullptr, want ? &jd : nullptr,
                   ji_row ? &ji : nullptr))
        return false;
      const double is = 1.0 / o.sigma;
      const Vec2 r = (p - o.xy) * is;
      const double sq = r.squaredNorm();
      const Rho rho = robust_rho(loss_, scale_, sq);
      const double w = std::sqrt(rho.slope);
      res[0] = w * r.x();
      res[1] = w * r.y();
      excess += std::max(0.0, rho.value - rho.slope * sq);
      if (!want) continue;
      const double ws = w * is;
      if (jc_row)
        for (int rr = 0; rr < 2; ++rr)
          for (int c = 0; c < nc; ++c) jc_row[rr * nc + c] = c < na ? jc(rr, c) * ws : 0;
      if (jd_row)
        for (int rr = 0; rr < 2; ++rr)
          for (int c = 0; c < 2; ++c) jd_row[rr * 2 + c] = jd(rr, c) * ws;
      if (ji_row)
        for (int rr = 0; rr < 2; ++rr)
          for (int c = 0; c < kIntrinsics; ++c) ji_row[rr * kIntrinsics + c] = ji(rr, c) * ws;
    }
    residuals[2 * n] = std::sqrt(excess);
    if (jcoef) std::fill(jcoef + 2 * n * nc, jcoef + (2 * n + 1) * nc, 0.0);
    if (jdir) std::fill(jdir + 4 * n, jdir + 4 * n + 2, 0.0);
    if (jint) std::fill(jint + 2 * n * kIntrinsics, jint + (2 * n + 1) * kIntrinsics, 0.0);
    return true;
  }

 private:
  const Model& m_;
  const Star& s_;
  const std::vector<Obs>& obs_;
  std::vector<int> index_;  // this star's observations
  const std::vector<char>& active_;
  KinematicOptions::Loss loss_;
  double scale_;
};

// Rotation b ← a that best maps directions a_k onto b_k (Wahba / Kabsch, SVD).
Mat3 wahba(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  Mat3 bm = Mat3::Zero();
  for (std::size_t k = 0; k < a.size(); ++k) bm += b[k] * a[k].transpose();
  Eigen::JacobiSVD<Mat3> svd(bm, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// P(χ² > x) for k = 2n degrees of freedom (exact for even k): e^{−x/2} Σ_{i<n} (x/2)^i / i!.
double chi2_survival_even(double x, int n) {
  const double h = 0.5 * x;
  double term = 1, sum = 0;
  for (int i = 0; i < n; ++i) {
    sum += term;
    term *= h / (i + 1);
  }
  return std::exp(-h) * sum;
}

struct WindowFrame {
  int frame = 0;
  double time_s = 0;
  std::vector<TrackedPoint> points;
};

// What a window gives per observation and per frame.
struct WindowFit {
  struct Point {
    int frame_index = 0;  // into the window's frames
    TrackedPoint src;
    Vec2 corrected = Vec2::Zero();
    double sigma = 0;
    CorrectionStatus status = CorrectionStatus::kNotFitted;
  };
  std::vector<Point> points;
  std::vector<KinematicFrame> frames;  // relative_attitude: R(t_i) (sensor t_c → t_i)
  std::vector<Mat3> rotations;         // R(t_i), same
  KinematicSummary summary;
  CameraModel camera;
};

class WindowFitter {
 public:
  WindowFitter(const CameraModel& camera, const KinematicTiming& timing,
               const KinematicOptions& options)
      : camera_(camera), timing_(timing), opt_(options) {}

  // Rates, σ and corrected points are computed for the frames [emit_begin, emit_end) only
  // (the ones the caller outputs from this window); the fit uses all frames.
  WindowFit fit(const std::deque<WindowFrame>& frames, int window_index, int emit_begin,
                int emit_end) const;

 private:
  CameraModel camera_;
  KinematicTiming timing_;
  KinematicOptions opt_;
};

WindowFit WindowFitter::fit(const std::deque<WindowFrame>& frames, int window_index, int emit_begin,
                            int emit_end) const {
  least_squares::load_ceres_module();  // once per process, not counted in the fit's time
  const auto start = std::chrono::steady_clock::now();
  WindowFit out;
  out.camera = camera_;
  const int nf = static_cast<int>(frames.size());
  const std::string where =
      nf ? fmt::format("window of frames {}–{} (t = {:.6g}–{:.6g} s)", frames.front().frame,
                       frames.back().frame, frames.front().time_s, frames.back().time_s)
         : std::string("empty window");

  // Stars with enough points in this window.
  std::unordered_map<int, int> count;
  for (const WindowFrame& f : frames)
    for (const TrackedPoint& p : f.points) ++count[p.trajectory];
  std::unordered_map<int, int> star_of;
  std::vector<Star> stars;
  std::vector<int> ids;
  for (const auto& [id, n] : count)
    if (n >= opt_.min_points_per_trajectory) ids.push_back(id);
  std::sort(ids.begin(), ids.end());
  for (int id : ids) {
    star_of[id] = static_cast<int>(stars.size());
    stars.emplace_back();
    stars.back().id = id;
  }
  if (stars.size() < 2)
    throw Error(fmt::format(
        "kinematic model: {} has {} trajectory(ies) with ≥ {} points; the rigid-rotation fit "
        "needs at least 2",
        where, stars.size(), opt_.min_points_per_trajectory));

  Model m;
  m.lens = Lens::from(camera_);
  m.refine = opt_.refine_focal_length || opt_.refine_principal_point || opt_.refine_radial_k1;
  m.intrinsics[0] = m.lens.f;
  m.intrinsics[1] = m.lens.cx;
  m.intrinsics[2] = m.lens.cy;
  m.intrinsics[3] = m.lens.k1;
  m.t_c = 0.5 * (frames.front().time_s + frames.back().time_s);
  m.h = std::max(0.5 * (frames.back().time_s - frames.front().time_s), 1e-3);

  // Observations; back-projected directions for the initial guess.
  std::vector<Obs> obs;
  std::vector<Vec3> dir;  // measured direction (sensor frame at the frame time)
  for (int fi = 0; fi < nf; ++fi) {
    for (const TrackedPoint& p : frames[fi].points) {
      WindowFit::Point wp;
      wp.frame_index = fi;
      wp.src = p;
      wp.corrected = Vec2(p.point.x, p.point.y);
      out.points.push_back(wp);
      auto it = star_of.find(p.trajectory);
      if (it == star_of.end()) continue;
      Obs o;
      o.star = it->second;
      o.frame = fi;
      o.xy = Vec2(p.point.x, p.point.y);
      o.sigma = p.point.sigma_xy > 0 ? p.point.sigma_xy : opt_.fallback_sigma_px;
      o.delay = std::clamp(p.point.y, 0.0, camera_.height - 1.0) * timing_.line_time_s;
      obs.push_back(o);
      dir.push_back(camera_.pixel_to_direction(o.xy));
    }
  }
  std::vector<std::size_t> obs_point;  // obs → out.points index
  for (std::size_t i = 0; i < out.points.size(); ++i)
    if (star_of.count(out.points[i].src.trajectory)) obs_point.push_back(i);

  // Initial constant rate from frame pairs (Wahba), median per component.
  std::vector<std::vector<int>> frame_obs(static_cast<std::size_t>(nf));
  for (std::size_t k = 0; k < obs.size(); ++k)
    frame_obs[obs[k].frame].push_back(static_cast<int>(k));
  Vec3 w0 = Vec3::Zero();
  std::vector<int> obs_of_star(stars.size(), -1);  // in frame i + lag
  std::vector<Vec3> from_dir, to_dir;
  for (int lag : {std::max(1, nf / 6), 1}) {
    std::vector<double> wx, wy, wz;
    for (int i = 0; i + lag < nf; ++i) {
      from_dir.clear();
      to_dir.clear();
      for (int kb : frame_obs[i + lag]) obs_of_star[obs[kb].star] = kb;
      for (int ka : frame_obs[i]) {
        const int kb = obs_of_star[obs[ka].star];
        if (kb < 0) continue;
        from_dir.push_back(dir[ka]);
        to_dir.push_back(dir[kb]);
      }
      for (int kb : frame_obs[i + lag]) obs_of_star[obs[kb].star] = -1;
      if (from_dir.size() < 2) continue;
      const Vec3 w =
          -log_so3(wahba(from_dir, to_dir)) / (frames[i + lag].time_s - frames[i].time_s);
      wx.push_back(w.x());
      wy.push_back(w.y());
      wz.push_back(w.z());
    }
    if (wx.empty()) continue;
    auto median = [](std::vector<double>& v) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    w0 = Vec3(median(wx), median(wy), median(wz));
    break;
  }
  for (int k = 0; k < 3; ++k) m.c[k] = w0[k] * m.h;
  m.order = 1;
  m.max_order = std::clamp(opt_.max_rate_order, 1, kMaxOrder);

  // Initial directions: mean of the measured directions rotated back to t_c.
  {
    std::vector<Vec3> sum(stars.size(), Vec3::Zero());
    for (std::size_t k = 0; k < obs.size(); ++k)
      sum[obs[k].star] += m.rotation(frames[obs[k].frame].time_s).transpose() * dir[k];
    for (std::size_t j = 0; j < stars.size(); ++j) {
      Star& s = stars[j];
      s.u0 = sum[j].normalized();
      const Vec3 ref = std::abs(s.u0.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
      s.e1 = s.u0.cross(ref).normalized();
      s.e2 = s.u0.cross(s.e1);
    }
  }

  // Exposure nodes: one node (mid-exposure) when the 3-node average differs from it by less
  // than 1 % of the smallest σ everywhere in the window at the initial guess.
  const double T = timing_.exposure_s;
  std::vector<double> ns, nw;
  auto build_nodes = [&](bool single) {
    exposure_nodes(opt_.exposure_subintervals, single, ns, nw);
    m.nodes_per_exposure = static_cast<int>(ns.size());
    m.node_weight = nw;
    m.nodes.clear();
    const bool rolling = timing_.line_time_s > 0;
    std::vector<std::size_t> frame_node0(static_cast<std::size_t>(nf));
    if (!rolling) {
      for (int fi = 0; fi < nf; ++fi) {
        frame_node0[fi] = m.nodes.size();
        for (double s : ns) m.nodes.push_back(node_at(m.tau_of(frames[fi].time_s + s * T)));
      }
    }
    for (Obs& o : obs) {
      if (rolling) {
        o.node0 = m.nodes.size();
        for (double s : ns)
          m.nodes.push_back(node_at(m.tau_of(frames[o.frame].time_s + o.delay + s * T)));
      } else {
        o.node0 = frame_node0[o.frame];
      }
    }
    m.update_nodes();
  };
  bool single = true;
  if (T > 0) {
    build_nodes(true);
    std::vector<Vec2> p1(obs.size());
    for (std::size_t k = 0; k < obs.size(); ++k)
      predict(m, stars[obs[k].star], obs[k], stars[obs[k].star].ab, p1[k], nullptr, nullptr,
              nullptr);
    build_nodes(false);
    double worst = 0;
    for (std::size_t k = 0; k < obs.size(); ++k) {
      Vec2 p3;
      if (predict(m, stars[obs[k].star], obs[k], stars[obs[k].star].ab, p3, nullptr, nullptr,
                  nullptr))
        worst = std::max(worst, (p3 - p1[k]).norm() / obs[k].sigma);
    }
    single = worst < 0.01;
  }
  build_nodes(single);

  // Ceres problem (solver/least_squares.h: Ceres in a module loaded on first use).
  NodeCallback callback(m);
  const std::unique_ptr<least_squares::Problem> problem =
      least_squares::make_ceres_problem(&callback);
  const double loss_scale = opt_.loss_scale_sigmas;
  std::vector<char> active(obs.size(), 1);  // 0: rejected as an outlier
  {
    std::vector<std::vector<int>> star_obs(stars.size());
    for (std::size_t k = 0; k < obs.size(); ++k)
      star_obs[static_cast<std::size_t>(obs[k].star)].push_back(static_cast<int>(k));
    for (std::size_t j = 0; j < stars.size(); ++j) {
      std::vector<double*> pb{m.c.data(), stars[j].ab};
      if (m.refine) pb.push_back(m.intrinsics);
      problem->add_residual_block(
          std::make_unique<StarCost>(m, stars[j], obs, std::move(star_obs[j]), active, opt_.loss,
                                     loss_scale),
          pb);
    }
  }
  if (m.refine) {
    std::vector<int> fixed;
    if (!opt_.refine_focal_length) fixed.push_back(0);
    if (!opt_.refine_principal_point) {
      fixed.push_back(1);
      fixed.push_back(2);
    }
    if (!opt_.refine_radial_k1) fixed.push_back(3);
    if (!fixed.empty()) problem->set_fixed_components(m.intrinsics, kIntrinsics, fixed);
  }
  // Levenberg–Marquardt, DENSE_SCHUR eliminating the star directions first.
  least_squares::SolverOptions so;
  so.max_iterations = opt_.max_iterations;
  so.function_tolerance = opt_.function_tolerance;
  so.elimination_groups.resize(2);
  for (Star& s : stars) so.elimination_groups[0].push_back(s.ab);
  so.elimination_groups[1].push_back(m.c.data());
  if (m.refine) so.elimination_groups[1].push_back(m.intrinsics);

  const int n_res = 2 * static_cast<int>(obs.size());
  auto n_params = [&](int order) {
    int p = 3 * order + 2 * static_cast<int>(stars.size());
    if (m.refine)
      p += (opt_.refine_focal_length ? 1 : 0) + (opt_.refine_principal_point ? 2 : 0) +
           (opt_.refine_radial_k1 ? 1 : 0);
    return p;
  };
  struct Saved {
    std::array<double, 3 * kMaxOrder> c;
    std::vector<std::array<double, 2>> ab;
    double intr[kIntrinsics];
  };
  auto save = [&] {
    Saved s;
    s.c = m.c;
    for (const Star& st : stars) s.ab.push_back({st.ab[0], st.ab[1]});
    std::copy(m.intrinsics, m.intrinsics + kIntrinsics, s.intr);
    return s;
  };
  auto restore = [&](const Saved& s) {
    m.c = s.c;
    for (std::size_t j = 0; j < stars.size(); ++j) {
      stars[j].ab[0] = s.ab[j][0];
      stars[j].ab[1] = s.ab[j][1];
    }
    std::copy(s.intr, s.intr + kIntrinsics, m.intrinsics);
    m.update_nodes();
  };

  const int min_order = std::clamp(opt_.min_rate_order, 1, kMaxOrder);
  const int max_order = m.max_order;
  // The active order: coefficients above it held at 0 (a subset manifold).
  auto set_order = [&](int order) {
    m.order = order;
    std::vector<int> fixed;
    for (int q = 3 * order; q < 3 * max_order; ++q) {
      m.c[q] = 0;
      fixed.push_back(q);
    }
    problem->set_fixed_components(m.c.data(), 3 * max_order, fixed);
    m.update_nodes();
  };
  auto solve = [&] {
    const least_squares::SolverSummary sum = problem->solve(so);
    if (!sum.usable)
      throw Error(fmt::format("kinematic model: {}: the solver failed: {}", where, sum.message));
    out.summary.iterations += sum.iterations;
    return sum;
  };
  std::vector<int> free_intr;  // refined intrinsics (indices into f, cx, cy, k1)
  if (m.refine) {
    if (opt_.refine_focal_length) free_intr.push_back(0);
    if (opt_.refine_principal_point) {
      free_intr.push_back(1);
      free_intr.push_back(2);
    }
    if (opt_.refine_radial_k1) free_intr.push_back(3);
  }
  // One pass over the points at the current parameters: residuals and the Gauss–Newton
  // normal-matrix blocks (robust weights, outliers left out) for the coefficients of orders
  // 1..coef_order and the refined intrinsics. It serves the score test (coef_order = K + 1),
  // the outlier rejection and the covariance (coef_order = K): one pass for all three when
  // the parameters did not change in between.
  struct Pass {
    int ng = 0, np = 0;  // coefficient columns; all columns (+ intrinsics)
    GlobalCov a;         // Σ w gᵀg
    GlobalVec grad;      // Σ w gᵀe (e = prediction − measurement, px)
    std::vector<GlobalBy2> b;
    std::vector<Eigen::Matrix2d> d;
    std::vector<Vec2> gu;
    std::vector<Vec2> resid;  // e per observation (px)
    std::vector<char> predicted;
    Saved at;  // the parameters it was computed at
  };
  auto normal_pass = [&](int coef_order) {
    Pass ps;
    const int saved_order = m.order;
    m.order = coef_order;  // coefficients above the active order are 0: predictions unchanged
    ps.ng = 3 * coef_order;
    ps.np = ps.ng + static_cast<int>(free_intr.size());
    const int np = ps.np, ng = ps.ng;
    ps.a = GlobalCov::Zero(np, np);
    ps.grad = GlobalVec::Zero(np);
    ps.b.assign(stars.size(), GlobalBy2::Zero(np, 2));
    ps.d.assign(stars.size(), Eigen::Matrix2d::Zero());
    ps.gu.assign(stars.size(), Vec2::Zero());
    ps.resid.assign(obs.size(), Vec2::Zero());
    ps.predicted.assign(obs.size(), 0);
    Eigen::Matrix<double, 2, 3 * kMaxOrder> jc;
    Eigen::Matrix2d jd;
    Mat24 ji = Mat24::Zero();
    double g[2][3 * kMaxOrder + kIntrinsics];
    for (std::size_t k = 0; k < obs.size(); ++k) {
      const Obs& o = obs[k];
      const Star& st = stars[o.star];
      Vec2 p;
      if (!predict(m, st, o, st.ab, p, &jc, &jd, m.refine ? &ji : nullptr)) continue;
      ps.predicted[k] = 1;
      const Vec2 e = p - o.xy;
      ps.resid[k] = e;
      const double r2 = e.squaredNorm() / (o.sigma * o.sigma);
      if (std::sqrt(r2) > opt_.outlier_sigmas) continue;
      const double w = robust_rho(opt_.loss, loss_scale, r2).slope / (o.sigma * o.sigma);
      for (int r = 0; r < 2; ++r) {
        for (int q = 0; q < ng; ++q) g[r][q] = jc(r, q);
        for (std::size_t q = 0; q < free_intr.size(); ++q)
          g[r][ng + static_cast<int>(q)] = ji(r, free_intr[q]);
      }
      GlobalBy2& bj = ps.b[o.star];
      for (int i = 0; i < np; ++i) {
        const double wg0 = w * g[0][i], wg1 = w * g[1][i];
        for (int j = 0; j <= i; ++j) ps.a(i, j) += wg0 * g[0][j] + wg1 * g[1][j];
        ps.grad(i) += wg0 * e.x() + wg1 * e.y();
        bj(i, 0) += wg0 * jd(0, 0) + wg1 * jd(1, 0);
        bj(i, 1) += wg0 * jd(0, 1) + wg1 * jd(1, 1);
      }
      ps.d[o.star].noalias() += w * jd.transpose() * jd;
      ps.gu[o.star].noalias() += w * jd.transpose() * e;
    }
    ps.a.triangularView<Eigen::StrictlyUpper>() = ps.a.transpose();
    m.order = saved_order;
    ps.at = save();
    return ps;
  };
  auto same_parameters = [&](const Saved& x) {
    if (x.c != m.c || !std::equal(x.intr, x.intr + kIntrinsics, m.intrinsics)) return false;
    for (std::size_t j = 0; j < stars.size(); ++j)
      if (x.ab[j][0] != stars[j].ab[0] || x.ab[j][1] != stars[j].ab[1]) return false;
    return true;
  };
  // Score (Lagrange-multiplier) test: the χ² decrease a Gauss–Newton step would gain by also
  // freeing the next order's coefficients, at the current solution (one pass over the
  // points instead of a solve). The camera parameters are left out of it.
  auto score_gain = [&](const Pass& ps) {
    const int n1 = ps.ng;
    GlobalCov a1 = ps.a.topLeftCorner(n1, n1);
    GlobalVec g1 = ps.grad.head(n1);
    for (std::size_t i = 0; i < stars.size(); ++i) {
      if (!(ps.d[i].determinant() > 0)) continue;
      const Eigen::Matrix2d di = ps.d[i].inverse();
      const auto bi = ps.b[i].topRows(n1);
      a1.noalias() -= bi * di * bi.transpose();
      g1.noalias() -= bi * (di * ps.gu[i]);
    }
    return g1.dot(a1.ldlt().solve(g1));
  };
  Pass pass;  // the last one computed
  bool have_pass = false;
  double best_bic = std::numeric_limits<double>::infinity();
  int best_order = 0;
  Saved best{};
  least_squares::SolverSummary last;
  bool first = true;
  for (int order = min_order; order <= max_order; ++order) {
    set_order(order);
    const least_squares::SolverSummary sum = solve();
    if (first) out.summary.initial_cost = sum.initial_cost;
    first = false;
    last = sum;
    const double bic = 2 * sum.final_cost + n_params(order) * std::log(std::max(n_res, 2));
    if (bic < best_bic) {
      best_bic = bic;
      best_order = order;
      best = save();
      // Try the next order only if a Gauss–Newton step with it could pay its BIC penalty.
      if (order < max_order) {
        pass = normal_pass(order + 1);
        have_pass = true;
        if (score_gain(pass) < 3 * std::log(std::max(n_res, 2))) break;
      }
    } else {
      break;
    }
  }
  set_order(best_order);
  restore(best);
  // Reject the outliers and polish: the Huber loss bounds a wrong point's pull but does not
  // remove it (15 wrong points at 150 σ doubled the error of the corrected points).
  {
    int rejected = 0;
    if (!have_pass || !same_parameters(pass.at)) {
      pass = normal_pass(best_order);
      have_pass = true;
    }
    for (std::size_t k = 0; k < obs.size(); ++k) {
      if (!pass.predicted[k]) continue;
      if (pass.resid[k].norm() / obs[k].sigma > opt_.outlier_sigmas) {
        active[k] = 0;
        ++rejected;
      }
    }
    if (rejected > 0) {
      last = solve();
      pass = normal_pass(best_order);
    }
  }
  out.summary.termination = last.message;
  out.summary.rate_order = best_order;
  const Lens lens = m.current_lens();
  if (m.refine) {
    out.camera.focal_length_mm = lens.f * camera_.pixel_pitch_mm;
    out.camera.cx = lens.cx;
    out.camera.cy = lens.cy;
    out.camera.k1 = lens.k1;
  }

  // Residuals, outliers, robust weights; normal matrix blocks for the covariance (the
  // pass's columns of the active order and the intrinsics).
  const int ng = 3 * m.order;
  const int np = ng + static_cast<int>(free_intr.size());
  std::vector<int> sel;  // pass columns → covariance columns
  for (int q = 0; q < ng; ++q) sel.push_back(q);
  for (std::size_t q = 0; q < free_intr.size(); ++q) sel.push_back(pass.ng + static_cast<int>(q));
  const GlobalCov a = pass.a(sel, sel);
  std::vector<GlobalBy2> bj(stars.size());
  for (std::size_t j = 0; j < stars.size(); ++j) bj[j] = pass.b[j](sel, Eigen::all);
  const std::vector<Eigen::Matrix2d>& dj = pass.d;
  std::vector<bool> outlier(obs.size(), false);
  std::vector<double> frame_chi2(static_cast<std::size_t>(nf), 0);
  std::vector<int> frame_in(static_cast<std::size_t>(nf), 0),
      frame_pts(static_cast<std::size_t>(nf), 0), frame_out(static_cast<std::size_t>(nf), 0);
  double chi2 = 0, sq_px = 0;
  int inliers = 0;
  auto global_jac = [&](const Eigen::Matrix<double, 2, 3 * kMaxOrder>& jc, const Mat24& ji) {
    GlobalJac g(2, np);
    g.leftCols(ng) = jc.leftCols(ng);
    for (std::size_t q = 0; q < free_intr.size(); ++q)
      g.col(ng + static_cast<int>(q)) = ji.col(free_intr[q]);
    return g;
  };
  for (std::size_t k = 0; k < obs.size(); ++k) {
    const Obs& o = obs[k];
    if (!pass.predicted[k]) {
      outlier[k] = true;
      continue;
    }
    const Vec2 e = pass.resid[k];
    const double r2 = e.squaredNorm() / (o.sigma * o.sigma);
    ++frame_pts[o.frame];
    if (std::sqrt(r2) > opt_.outlier_sigmas) {
      outlier[k] = true;
      ++frame_out[o.frame];
      continue;
    }
    chi2 += r2;
    sq_px += e.squaredNorm();
    ++inliers;
    frame_chi2[o.frame] += r2;
    ++frame_in[o.frame];
  }
  const int dof = std::max(1, 2 * inliers - n_params(m.order));
  const double chi2_dof = chi2 / dof;
  const double scale2 = std::max(1.0, chi2_dof);
  // Schur complement over the directions.
  std::vector<Eigen::Matrix2d> dinv(stars.size());
  GlobalCov schur = a;
  for (std::size_t j = 0; j < stars.size(); ++j) {
    dinv[j] = dj[j].determinant() > 0 ? Eigen::Matrix2d(dj[j].inverse()) : Eigen::Matrix2d::Zero();
    schur -= bj[j] * dinv[j] * bj[j].transpose();
  }
  GlobalCov cov_g = GlobalCov::Zero(np, np);
  {
    Eigen::SelfAdjointEigenSolver<GlobalCov> es(GlobalCov(0.5 * (schur + schur.transpose())));
    const double top = es.eigenvalues().cwiseAbs().maxCoeff();
    for (int i = 0; i < np; ++i) {
      const double ev = es.eigenvalues()(i);
      if (ev > 1e-12 * top && ev > 0)
        cov_g += es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose() / ev;
    }
  }
  cov_g *= scale2;

  // Per frame: rate, σ, rotation, misfit.
  const bool window_misfit = chi2_dof > opt_.misfit_chi2;
  out.frames.resize(static_cast<std::size_t>(nf));
  out.rotations.resize(static_cast<std::size_t>(nf));
  for (int fi = 0; fi < nf; ++fi) {
    KinematicFrame& kf = out.frames[fi];
    kf.frame = frames[fi].frame;
    kf.time_s = frames[fi].time_s;
    kf.window = window_index;
    out.rotations[fi] = m.rotation(kf.time_s);
    kf.points = frame_pts[fi];
    kf.outliers = frame_out[fi];
    kf.chi2_per_dof = frame_in[fi] ? frame_chi2[fi] / (2.0 * frame_in[fi]) : 0;
    kf.misfit = window_misfit ||
                (frame_in[fi] > 0 &&
                 chi2_survival_even(frame_chi2[fi], frame_in[fi]) < opt_.misfit_frame_p) ||
                (kf.points > 0 && kf.outliers > opt_.misfit_outlier_fraction * kf.points);
    if (fi < emit_begin || fi >= emit_end) continue;  // not output from this window
    kf.omega = m.omega(kf.time_s);
    // σ of ω: numerical derivative with respect to the coefficients.
    Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, 3 * kMaxOrder> gw(3, ng);
    for (int q = 0; q < ng; ++q) {
      double& cq = m.c[q];
      const double keep = cq, step = 1e-7;
      cq = keep + step;
      const Vec3 wp = m.omega(kf.time_s);
      cq = keep - step;
      gw.col(q) = (wp - m.omega(kf.time_s)) / (2 * step);
      cq = keep;
    }
    const Eigen::Matrix3d cw = gw * cov_g.topLeftCorner(ng, ng) * gw.transpose();
    kf.omega_sigma = cw.diagonal().cwiseMax(0).cwiseSqrt();
  }

  // Corrected points at the frame time (global-shutter equivalent) with σ.
  Model mid = m;
  mid.nodes_per_exposure = 1;
  mid.node_weight = {1.0};
  mid.nodes.resize(static_cast<std::size_t>(nf));
  for (int fi = 0; fi < nf; ++fi) mid.nodes[fi] = node_at(m.tau_of(frames[fi].time_s));
  mid.update_nodes();
  // Per star: C_gu = −C_g B_j D_j⁻¹, C_uu = s²·D_j⁻¹ + D_j⁻¹ B_jᵀ C_g B_j D_j⁻¹ (C_g scaled).
  std::vector<GlobalBy2> cgu(stars.size());
  std::vector<Eigen::Matrix2d> cuu(stars.size());
  for (std::size_t j = 0; j < stars.size(); ++j) {
    const GlobalBy2 cb = cov_g * bj[j];
    cgu[j] = -cb * dinv[j];
    cuu[j] = scale2 * dinv[j] + dinv[j] * (bj[j].transpose() * cb) * dinv[j];
  }
  for (std::size_t k = 0; k < obs.size(); ++k) {
    WindowFit::Point& wp = out.points[obs_point[k]];
    const Obs& o = obs[k];
    if (o.frame < emit_begin || o.frame >= emit_end) continue;
    if (out.frames[o.frame].misfit) {
      wp.status = CorrectionStatus::kModelMisfit;
      continue;
    }
    if (outlier[k]) {
      wp.status = CorrectionStatus::kNoCandidate;
      continue;
    }
    Obs om = o;
    om.node0 = static_cast<std::size_t>(o.frame);
    const Star& s = stars[o.star];
    Vec2 p;
    Eigen::Matrix<double, 2, 3 * kMaxOrder> jc;
    Eigen::Matrix2d jd;
    Mat24 ji = Mat24::Zero();
    if (!predict(mid, s, om, s.ab, p, &jc, &jd, m.refine ? &ji : nullptr)) {
      wp.status = CorrectionStatus::kNoCandidate;
      continue;
    }
    // cov[g·δθ + jd·δu] with the joint covariance [[C_g, C_gu], [C_guᵀ, C_uu]].
    const GlobalJac g = global_jac(jc, ji);
    // (coefficient-based products: the sizes are small, GEMM's set-up would dominate)
    const GlobalJac h = g.lazyProduct(cov_g) + jd.lazyProduct(cgu[o.star].transpose());
    const Eigen::Matrix2d gu = g.lazyProduct(cgu[o.star]) + jd * cuu[o.star];
    const Eigen::Matrix2d cov = h.lazyProduct(g.transpose()) + gu * jd.transpose();
    wp.corrected = p;
    wp.sigma = std::sqrt(std::max(0.0, 0.5 * cov.trace()));
    wp.status = CorrectionStatus::kCorrected;
  }

  KinematicSummary& su = out.summary;
  su.windows = 1;
  su.final_cost = last.final_cost;
  su.points = static_cast<int>(obs.size());
  su.trajectories = static_cast<int>(stars.size());
  su.outliers = static_cast<int>(std::count(outlier.begin(), outlier.end(), true));
  su.not_fitted = static_cast<int>(out.points.size() - obs.size());
  su.residual_rms_px = inliers ? std::sqrt(sq_px / (2.0 * inliers)) : 0;
  su.chi2_per_dof = chi2_dof;
  su.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

void check_point(const CameraModel& camera, double margin, int trajectory, const StarPoint& p) {
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.time_s) ||
      !std::isfinite(p.sigma_xy) || p.sigma_xy < 0)
    throw Error(fmt::format(
        "kinematic model: trajectory {} frame {}: non-finite or negative value (x = {}, y = {}, "
        "time_s = {}, sigma_xy = {})",
        trajectory, p.frame, p.x, p.y, p.time_s, p.sigma_xy));
  if (p.x < -0.5 - margin || p.x > camera.width - 0.5 + margin || p.y < -0.5 - margin ||
      p.y > camera.height - 0.5 + margin)
    throw Error(fmt::format(
        "kinematic model: trajectory {} frame {}: point ({:.2f}, {:.2f}) lies outside the "
        "camera's {}×{} image: the camera does not match the data's image size",
        trajectory, p.frame, p.x, p.y, camera.width, camera.height));
}

}  // namespace

void KinematicOptions::validate() const {
  auto fail = [](const char* field, const std::string& what) {
    throw Error(fmt::format("kinematic options: {} {}", field, what));
  };
  if (min_rate_order < 1 || min_rate_order > kMaxOrder)
    fail("min_rate_order", fmt::format("must be in 1..{}", kMaxOrder));
  if (max_rate_order < min_rate_order || max_rate_order > kMaxOrder)
    fail("max_rate_order", fmt::format("must be in min_rate_order..{}", kMaxOrder));
  if (!(loss_scale_sigmas > 0)) fail("loss_scale_sigmas", "must be > 0");
  if (!(outlier_sigmas > 0)) fail("outlier_sigmas", "must be > 0");
  if (!(fallback_sigma_px > 0)) fail("fallback_sigma_px", "must be > 0");
  if (!(misfit_chi2 > 0)) fail("misfit_chi2", "must be > 0");
  if (!(misfit_frame_p > 0 && misfit_frame_p < 1)) fail("misfit_frame_p", "must be in (0, 1)");
  if (!(misfit_outlier_fraction >= 0 && misfit_outlier_fraction <= 1))
    fail("misfit_outlier_fraction", "must be in [0, 1]");
  if (min_points_per_trajectory < 2) fail("min_points_per_trajectory", "must be ≥ 2");
  if (exposure_subintervals < 1) fail("exposure_subintervals", "must be ≥ 1");
  if (!(image_margin_px >= 0)) fail("image_margin_px", "must be ≥ 0");
  if (max_iterations < 1) fail("max_iterations", "must be ≥ 1");
  if (window_frames < 0) fail("window_frames", "must be ≥ 0 (0 = one fit)");
  if (window_frames > 0 && (overlap_frames < 2 || overlap_frames >= window_frames))
    fail("overlap_frames", "must be in 2..window_frames−1");
}

std::string KinematicSummary::brief_report() const {
  return fmt::format(
      "kinematic fit: {} window(s), {} iterations, cost {:.6g} → {:.6g}, {} points of {} "
      "trajectories, rate order {}, residual RMS {:.4f} px (χ²/dof {:.3f}), {} outliers, {} "
      "not fitted, {} misfit frames, {:.1f} ms ({})",
      windows, iterations, initial_cost, final_cost, points, trajectories, rate_order,
      residual_rms_px, chi2_per_dof, outliers, not_fitted, misfit_frames, time_s * 1e3,
      termination);
}

// ---------------------------------------------------------------------------------------
// Streaming windows.

struct KinematicStream::State {
  WindowFitter fitter;
  KinematicOptions opt;
  CameraModel camera;
  std::deque<WindowFrame> buffer;
  int emitted_in_buffer = 0;  // the first frames of the buffer that were output already
  int windows = 0;
  bool finished = false;
  bool have_last = false;
  int last_frame = 0;
  double last_time = 0;
  Mat3 anchor_attitude = Mat3::Identity();  // sequence attitude of the last output frame
  std::vector<CorrectedPoint> points;
  std::vector<KinematicFrame> frames;
  KinematicSummary summary;
  double weighted_sq = 0;  // Σ rms²·points for the summary's RMS

  State(const CameraModel& c, const KinematicTiming& t, const KinematicOptions& o)
      : fitter(c, t, o), opt(o), camera(c) {}

  int window_size() const {
    return opt.window_frames > 0 ? opt.window_frames : std::numeric_limits<int>::max();
  }

  // Fits the whole buffer and outputs frames [emitted_in_buffer, emit_end).
  void fit_and_emit(int emit_end) {
    WindowFit fit = fitter.fit(buffer, windows, emitted_in_buffer, emit_end);
    camera = fit.camera;
    // Chain the attitude: the anchor is the last output frame (in this window), or the
    // window's first frame for the first window.
    const int anchor = emitted_in_buffer > 0 ? emitted_in_buffer - 1 : 0;
    const Mat3 base = anchor_attitude;  // identity for the first window
    const Mat3 r_anchor_t = fit.rotations[anchor].transpose();
    for (int fi = emitted_in_buffer; fi < emit_end; ++fi) {
      KinematicFrame kf = fit.frames[fi];
      const Mat3 seq = fit.rotations[fi] * r_anchor_t * base;
      kf.relative_attitude = Eigen::Quaterniond(seq).normalized();
      if (kf.relative_attitude.w() < 0) kf.relative_attitude.coeffs() *= -1;
      if (kf.misfit) ++summary.misfit_frames;
      frames.push_back(kf);
      if (fi == emit_end - 1) anchor_attitude = seq;
    }
    for (const WindowFit::Point& p : fit.points) {
      if (p.frame_index < emitted_in_buffer || p.frame_index >= emit_end) continue;
      CorrectedPoint cp;
      cp.trajectory = p.src.trajectory;
      cp.point = p.src.point;
      cp.status = p.status;
      const bool corrected = p.status == CorrectionStatus::kCorrected;
      cp.x_corr = corrected ? p.corrected.x() : p.src.point.x;
      cp.y_corr = corrected ? p.corrected.y() : p.src.point.y;
      cp.sigma_corr = corrected ? p.sigma : 0;
      points.push_back(cp);
    }
    const KinematicSummary& s = fit.summary;
    summary.windows += 1;
    summary.iterations += s.iterations;
    summary.initial_cost += s.initial_cost;
    summary.final_cost += s.final_cost;
    summary.points += s.points;
    summary.trajectories += s.trajectories;
    summary.outliers += s.outliers;
    summary.not_fitted += s.not_fitted;
    summary.rate_order = std::max(summary.rate_order, s.rate_order);
    weighted_sq += s.residual_rms_px * s.residual_rms_px * std::max(1, s.points - s.outliers);
    summary.chi2_per_dof = std::max(summary.chi2_per_dof, s.chi2_per_dof);
    summary.time_s += s.time_s;
    summary.termination = s.termination;
    ++windows;
    emitted_in_buffer = emit_end;
  }
};

KinematicStream::KinematicStream(const CameraModel& camera, const KinematicTiming& timing,
                                 const KinematicOptions& options) {
  options.validate();
  camera.validate();
  if (!(timing.exposure_s >= 0) || !std::isfinite(timing.exposure_s))
    throw Error(
        fmt::format("kinematic model: exposure_s must be ≥ 0 s, got {}", timing.exposure_s));
  if (!(timing.line_time_s >= 0) || !std::isfinite(timing.line_time_s))
    throw Error(
        fmt::format("kinematic model: line_time_s must be ≥ 0 s, got {}", timing.line_time_s));
  state_ = std::make_unique<State>(camera, timing, options);
}

KinematicStream::~KinematicStream() = default;

void KinematicStream::add_frame(int frame, double time_s, const std::vector<TrackedPoint>& points) {
  State& s = *state_;
  if (s.finished) throw Error("kinematic stream: add_frame() after finish()");
  if (!std::isfinite(time_s))
    throw Error(
        fmt::format("kinematic model: frame {} has no finite time (time_s = {})", frame, time_s));
  if (s.have_last && !(frame > s.last_frame))
    throw Error(fmt::format("kinematic model: frames not increasing: frame {} after frame {}",
                            frame, s.last_frame));
  if (s.have_last && !(time_s > s.last_time))
    throw Error(fmt::format(
        "kinematic model: times not increasing: frame {} at {} s after frame {} at {} s", frame,
        time_s, s.last_frame, s.last_time));
  for (const TrackedPoint& p : points) {
    check_point(s.camera, s.opt.image_margin_px, p.trajectory, p.point);
    if (p.point.frame != frame ||
        std::abs(p.point.time_s - time_s) > 1e-9 * std::max(1.0, std::abs(time_s)))
      throw Error(fmt::format(
          "kinematic model: trajectory {}: point of frame {} at {} s given with frame {} at {} s "
          "(one frame, one time)",
          p.trajectory, p.point.frame, p.point.time_s, frame, time_s));
  }
  s.have_last = true;
  s.last_frame = frame;
  s.last_time = time_s;
  s.buffer.push_back(WindowFrame{frame, time_s, points});
  const int w = s.window_size();
  if (static_cast<int>(s.buffer.size()) == w) {
    const int o = s.opt.overlap_frames;
    s.fit_and_emit(w - o / 2);
    const int step = w - o;
    for (int i = 0; i < step; ++i) s.buffer.pop_front();
    s.emitted_in_buffer -= step;
  }
}

void KinematicStream::finish() {
  State& s = *state_;
  if (s.finished) return;
  s.finished = true;
  const int n = static_cast<int>(s.buffer.size());
  if (n > s.emitted_in_buffer) s.fit_and_emit(n);
  s.summary.residual_rms_px =
      s.summary.points > 0
          ? std::sqrt(s.weighted_sq / std::max(1, s.summary.points - s.summary.outliers))
          : 0;
  s.buffer.clear();
}

std::vector<CorrectedPoint> KinematicStream::take_points() { return std::move(state_->points); }
std::vector<KinematicFrame> KinematicStream::take_frames() { return std::move(state_->frames); }
const KinematicSummary& KinematicStream::summary() const { return state_->summary; }
const CameraModel& KinematicStream::camera() const { return state_->camera; }

KinematicResult correct_kinematic(const std::vector<Trajectory>& trajectories,
                                  const CameraModel& camera, const KinematicTiming& timing,
                                  const KinematicOptions& options) {
  options.validate();
  camera.validate();
  // Group points by frame; one time per frame, times increasing with frame.
  std::map<int, std::vector<TrackedPoint>> by_frame;
  std::map<int, double> frame_time;
  std::unordered_map<int, int> seen_ids;
  for (const Trajectory& t : trajectories) {
    if (seen_ids[t.id]++)
      throw Error(fmt::format("kinematic model: trajectory id {} appears twice", t.id));
    for (const StarPoint& p : t.points) {
      check_point(camera, options.image_margin_px, t.id, p);
      auto [it, inserted] = frame_time.emplace(p.frame, p.time_s);
      if (!inserted && std::abs(it->second - p.time_s) > 1e-9 * std::max(1.0, std::abs(p.time_s)))
        throw Error(
            fmt::format("kinematic model: frame {} has two times ({} s and {} s, trajectory {})",
                        p.frame, it->second, p.time_s, t.id));
      by_frame[p.frame].push_back(TrackedPoint{t.id, p});
    }
  }
  KinematicStream stream(camera, timing, options);
  for (auto& [frame, pts] : by_frame) stream.add_frame(frame, frame_time[frame], pts);
  stream.finish();
  KinematicResult result;
  std::vector<CorrectedPoint> pts = stream.take_points();
  result.frames = stream.take_frames();
  result.summary = stream.summary();
  result.camera = stream.camera();
  // Back to the input order: grouped by trajectory, points as given.
  std::unordered_map<std::uint64_t, std::size_t> index;
  auto key = [](int id, int frame) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(id)) << 32) |
           static_cast<std::uint32_t>(frame);
  };
  index.reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    index[key(pts[i].trajectory, pts[i].point.frame)] = i;
  result.points.reserve(pts.size());
  for (const Trajectory& t : trajectories)
    for (const StarPoint& p : t.points) result.points.push_back(pts[index.at(key(t.id, p.frame))]);
  return result;
}

}  // namespace startrail
