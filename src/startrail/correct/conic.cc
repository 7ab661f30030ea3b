#include "startrail/correct/conic.h"

#include <algorithm>
#include <cmath>

namespace startrail {
namespace {

// Symmetric 3 × 3 matrix of a conic in homogeneous coordinates (u, v, 1), row-major.
//   [ A   B/2 D/2 ]
//   [ B/2 C   E/2 ]
//   [ D/2 E/2 F   ]
struct Sym3 {
  double m[3][3];
};

Sym3 matrix_of(const Conic& q) {
  Sym3 s;
  s.m[0][0] = q.a;
  s.m[1][1] = q.c;
  s.m[2][2] = q.f;
  s.m[0][1] = s.m[1][0] = 0.5 * q.b;
  s.m[0][2] = s.m[2][0] = 0.5 * q.d;
  s.m[1][2] = s.m[2][1] = 0.5 * q.e;
  return s;
}

double det3(const Sym3& s) {
  const auto& m = s.m;
  return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
         m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
         m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

// Adjugate (= cofactor matrix, the matrix being symmetric).
Sym3 adjugate(const Sym3& s) {
  const auto& m = s.m;
  Sym3 b;
  b.m[0][0] = m[1][1] * m[2][2] - m[1][2] * m[1][2];
  b.m[1][1] = m[0][0] * m[2][2] - m[0][2] * m[0][2];
  b.m[2][2] = m[0][0] * m[1][1] - m[0][1] * m[0][1];
  b.m[0][1] = b.m[1][0] = m[0][2] * m[1][2] - m[0][1] * m[2][2];
  b.m[0][2] = b.m[2][0] = m[0][1] * m[1][2] - m[1][1] * m[0][2];
  b.m[1][2] = b.m[2][1] = m[0][1] * m[0][2] - m[0][0] * m[1][2];
  return b;
}

double max_abs(const Sym3& s) {
  double r = 0;
  for (const auto& row : s.m)
    for (double v : row) r = std::max(r, std::abs(v));
  return r;
}

Conic scaled(const Conic& q, double k) {
  return {q.a * k, q.b * k, q.c * k, q.d * k, q.e * k, q.f * k};
}

Conic sum(const Conic& p, const Conic& q, double lambda) {
  return {p.a + lambda * q.a, p.b + lambda * q.b, p.c + lambda * q.c,
          p.d + lambda * q.d, p.e + lambda * q.e, p.f + lambda * q.f};
}

// Real roots of c3 t³ + c2 t² + c1 t + c0 (c3 != 0), polished by Newton steps.
int solve_cubic(double c3, double c2, double c1, double c0, double roots[3]) {
  const double inv = 1 / c3;
  const double a = c2 * inv, b = c1 * inv, c = c0 * inv;
  const double q = (a * a - 3 * b) * (1.0 / 9);
  const double r = (2 * a * a * a - 9 * a * b + 27 * c) * (1.0 / 54);
  const double q3 = q * q * q;
  int n = 0;
  if (r * r < q3) {
    const double theta = std::acos(std::clamp(r / std::sqrt(q3), -1.0, 1.0));
    const double sq = -2 * std::sqrt(q);
    // cos((θ ± 2π)/3) from cos(θ/3) and sin(θ/3) >= 0 (θ/3 in [0, π/3]): one cosine.
    const double ct = std::cos(theta / 3), st = std::sqrt(std::max(0.0, 1 - ct * ct));
    constexpr double kHalfSqrt3 = 0.8660254037844386;
    roots[0] = sq * ct - a / 3;
    roots[1] = sq * (-0.5 * ct - kHalfSqrt3 * st) - a / 3;
    roots[2] = sq * (-0.5 * ct + kHalfSqrt3 * st) - a / 3;
    n = 3;
  } else {
    const double big = -std::copysign(std::cbrt(std::abs(r) + std::sqrt(r * r - q3)), r);
    const double small = big != 0 ? q / big : 0;
    roots[0] = big + small - a / 3;
    n = 1;
  }
  for (int i = 0; i < n; ++i) {
    double t = roots[i];
    for (int it = 0; it < 2; ++it) {
      const double f = ((t + a) * t + b) * t + c;
      const double df = (3 * t + 2 * a) * t + b;
      if (df == 0) break;
      const double step = f / df;
      t -= step;
      if (std::abs(step) <= 1e-16 * std::max(1.0, std::abs(t))) break;
    }
    if (std::isfinite(t)) roots[i] = t;
  }
  return n;
}

// Collects candidate points (frame coordinates) before polishing.
struct Collector {
  Vec2 pts[8];
  int n = 0;
  bool infinite = false;
  void add(double u, double v) {
    if (n < 8 && std::isfinite(u) && std::isfinite(v)) pts[n++] = {u, v};
  }
};

// Points of line l0 u + l1 v + l2 = 0 on conic q (matrix s).
void intersect_line(const double l[3], const Sym3& s, const ConicBox* box, Collector& out) {
  const double n2 = l[0] * l[0] + l[1] * l[1];
  if (box) {  // a line that misses the box holds no point of interest
    const double v00 = l[0] * box->x_min + l[1] * box->y_min + l[2];
    const double v01 = l[0] * box->x_min + l[1] * box->y_max + l[2];
    const double v10 = l[0] * box->x_max + l[1] * box->y_min + l[2];
    const double v11 = l[0] * box->x_max + l[1] * box->y_max + l[2];
    if ((v00 > 0 && v01 > 0 && v10 > 0 && v11 > 0) || (v00 < 0 && v01 < 0 && v10 < 0 && v11 < 0))
      return;
  }
  // A line at (or practically at) infinity holds no finite intersection of interest.
  if (!(n2 > 1e-24 * l[2] * l[2]) || n2 == 0) return;
  const double inv_n2 = 1.0 / n2;
  const double inv = std::sqrt(inv_n2);
  const double p0[3] = {-l[2] * l[0] * inv_n2, -l[2] * l[1] * inv_n2, 1.0};
  const double dir[3] = {-l[1] * inv, l[0] * inv, 0.0};
  double mp[3], md[3];
  for (int i = 0; i < 3; ++i) {
    mp[i] = s.m[i][0] * p0[0] + s.m[i][1] * p0[1] + s.m[i][2] * p0[2];
    md[i] = s.m[i][0] * dir[0] + s.m[i][1] * dir[1];
  }
  double alpha = md[0] * dir[0] + md[1] * dir[1];
  double beta = 2 * (mp[0] * dir[0] + mp[1] * dir[1]);
  double gamma = mp[0] * p0[0] + mp[1] * p0[1] + mp[2];
  const double big = std::max({std::abs(alpha), std::abs(beta), std::abs(gamma)});
  if (big == 0) {
    out.infinite = true;
    return;
  }
  const double inv_big = 1 / big;
  alpha *= inv_big;
  beta *= inv_big;
  gamma *= inv_big;
  constexpr double kZero = 1e-12;
  auto emit = [&](double t) { out.add(p0[0] + t * dir[0], p0[1] + t * dir[1]); };
  if (std::abs(alpha) <= kZero) {
    if (std::abs(beta) <= kZero) {
      if (std::abs(gamma) <= kZero) out.infinite = true;  // the line lies on the conic
      return;
    }
    emit(-gamma / beta);
    return;
  }
  double disc = beta * beta - 4 * alpha * gamma;
  const double disc_scale = beta * beta + std::abs(4 * alpha * gamma);
  if (disc < 0) {
    if (disc < -1e-10 * disc_scale) return;  // no real point
    disc = 0;                                // tangent: a double point lost to rounding
  }
  const double root = std::sqrt(disc);
  const double qq = -0.5 * (beta + std::copysign(root, beta));
  if (qq == 0) {  // beta = 0 and disc = 0: t = 0 double
    emit(0);
    return;
  }
  emit(qq / alpha);
  if (disc > 0) emit(gamma / qq);
}

// Splits the degenerate conic d into its real lines and intersects them with q. When d is a
// pair of complex-conjugate lines, its only real point is tested against q.
void intersect_degenerate(const Sym3& d, const Sym3& q, const Conic& qc, const ConicBox* box,
                          Collector& out) {
  const Sym3 b = adjugate(d);
  const double dmax = max_abs(d);
  int i = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(b.m[k][k]) > std::abs(b.m[i][i])) i = k;
  const double bii = b.m[i][i];
  if (std::abs(bii) <= 1e-10 * dmax * dmax) {
    // Rank one: d = ±l lᵀ, a double line; any row with the largest diagonal is l.
    int j = 0;
    for (int k = 1; k < 3; ++k)
      if (std::abs(d.m[k][k]) > std::abs(d.m[j][j])) j = k;
    if (d.m[j][j] == 0) return;
    const double l[3] = {d.m[j][0], d.m[j][1], d.m[j][2]};
    intersect_line(l, q, box, out);
    return;
  }
  if (bii > 0) {
    // Complex-conjugate lines meeting at one real point p = B[:, i] / sqrt(B_ii).
    const double w = b.m[2][i];
    if (std::abs(w) <= 1e-12 * std::sqrt(bii)) return;  // at infinity
    const double u = b.m[0][i] / w, v = b.m[1][i] / w;
    const double scale = std::max(1.0, u * u + v * v);
    if (std::abs(qc(u, v)) <= 1e-9 * scale) out.add(u, v);
    return;
  }
  // Real line pair d = g hᵀ + h gᵀ: adj(d) = −p pᵀ with p = g × h, and d + [p]× is rank one
  // (2 h gᵀ or 2 g hᵀ), whose rows are ∝ one line and columns ∝ the other.
  const double s = 1.0 / std::sqrt(-bii);
  const double p[3] = {b.m[0][i] * s, b.m[1][i] * s, b.m[2][i] * s};
  double c[3][3];
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) c[r][k] = d.m[r][k];
  c[0][1] += p[2];
  c[0][2] -= p[1];
  c[1][0] -= p[2];
  c[1][2] += p[0];
  c[2][0] += p[1];
  c[2][1] -= p[0];
  int br = 0, bc = 0;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      if (std::abs(c[r][k]) > std::abs(c[br][bc])) {
        br = r;
        bc = k;
      }
  const double g[3] = {c[br][0], c[br][1], c[br][2]};
  const double h[3] = {c[0][bc], c[1][bc], c[2][bc]};
  intersect_line(g, q, box, out);
  intersect_line(h, q, box, out);
}

// Newton steps on (p, q) from x, keeping a step only when it lowers the residual; stops when
// both residuals are at rounding level. Returns whether the point lies on both curves: first
// order distance |f| / |∇f| <= 1e-6 frame units for each (|f| <= 1e-12 at a singular point).
bool polish(const Conic& p, const Conic& q, Vec2& x) {
  double fp = p(x.x, x.y), fq = q(x.x, x.y);
  double r = fp * fp + fq * fq;
  double pu = 0, pv = 0, qu = 0, qv = 0;
  for (int it = 0;; ++it) {
    pu = 2 * p.a * x.x + p.b * x.y + p.d;
    pv = p.b * x.x + 2 * p.c * x.y + p.e;
    qu = 2 * q.a * x.x + q.b * x.y + q.d;
    qv = q.b * x.x + 2 * q.c * x.y + q.e;
    if (it == 4 || r <= 1e-30) break;
    const double det = pu * qv - pv * qu;
    if (det == 0 || !std::isfinite(det)) break;
    const Vec2 next{x.x - (fp * qv - pv * fq) / det, x.y - (pu * fq - fp * qu) / det};
    const double fpn = p(next.x, next.y), fqn = q(next.x, next.y);
    const double rn = fpn * fpn + fqn * fqn;
    if (!(rn < r)) break;
    x = next;
    fp = fpn;
    fq = fqn;
    r = rn;
  }
  constexpr double kOn = 1e-6;
  const double gp2 = std::max(pu * pu + pv * pv, 1e-12), gq2 = std::max(qu * qu + qv * qv, 1e-12);
  return fp * fp <= kOn * kOn * gp2 && fq * fq <= kOn * kOn * gq2;
}

}  // namespace

Conic Conic::in_frame(double cx, double cy, double s) const {
  // x = cx + s u, y = cy + s v.
  Conic r;
  r.a = a * s * s;
  r.b = b * s * s;
  r.c = c * s * s;
  r.d = s * (2 * a * cx + b * cy + d);
  r.e = s * (2 * c * cy + b * cx + e);
  r.f = (*this)(cx, cy);
  return r;
}

bool Conic::may_cross(const ConicBox& box) const {
  const double x = 0.5 * (box.x_min + box.x_max), y = 0.5 * (box.y_min + box.y_max);
  const double hx = 0.5 * (box.x_max - box.x_min), hy = 0.5 * (box.y_max - box.y_min);
  const double r2 = hx * hx + hy * hy;
  const double gx = 2 * a * x + b * y + d, gy = b * x + 2 * c * y + e;
  // Frobenius norm of the Hessian [[2A, B], [B, 2C]] bounds its spectral norm.
  const double h = std::sqrt(4 * a * a + 2 * b * b + 4 * c * c);
  const double bound = std::sqrt((gx * gx + gy * gy) * r2) + 0.5 * h * r2;
  return !(std::abs((*this)(x, y)) > bound * (1 + 1e-12));
}

double Conic::max_abs() const {
  return std::max({std::abs(a), std::abs(b), std::abs(c), std::abs(d), std::abs(e), std::abs(f)});
}

PreparedConic prepare_conic(const Conic& c, const ConicFrame& frame) {
  PreparedConic r;
  const Conic u = c.in_frame(frame.cx, frame.cy, frame.scale);
  const double m = u.max_abs();
  if (!std::isfinite(m)) {
    r.state = PreparedConic::kNonFinite;
    return r;
  }
  if (m == 0) {
    r.state = PreparedConic::kZero;
    return r;
  }
  r.unit = scaled(u, 1.0 / m);
  r.det = det3(matrix_of(r.unit));
  return r;
}

ConicIntersection intersect_conics(const Conic& p, const Conic& q, const ConicFrame& frame,
                                   const ConicBox* box) {
  return intersect_prepared(prepare_conic(p, frame), prepare_conic(q, frame), frame, box);
}

ConicIntersection intersect_prepared(const PreparedConic& pp, const PreparedConic& pq,
                                     const ConicFrame& frame, const ConicBox* box) {
  ConicIntersection result;
  if (pp.state == PreparedConic::kNonFinite || pq.state == PreparedConic::kNonFinite) return result;
  if (pp.state == PreparedConic::kZero || pq.state == PreparedConic::kZero) {
    result.infinite = true;
    return result;
  }
  Conic p = pp.unit, q = pq.unit;
  // Coincident (proportional) conics: q = r p with r from p's largest coefficient (±1 after
  // the scaling to unit largest coefficient).
  {
    const double pc[6] = {p.a, p.b, p.c, p.d, p.e, p.f}, qc[6] = {q.a, q.b, q.c, q.d, q.e, q.f};
    int k = 0;
    for (int i = 1; i < 6; ++i)
      if (std::abs(pc[i]) > std::abs(pc[k])) k = i;
    const double r = qc[k] / pc[k];
    double worst = 0;
    for (int i = 0; i < 6; ++i) worst = std::max(worst, std::abs(qc[i] - r * pc[i]));
    if (worst <= 1e-12) {
      result.infinite = true;
      return result;
    }
  }
  // The box in the frame, grown by a margin for the error of unpolished points.
  ConicBox frame_box{};
  if (box) {
    const double margin = 1e-6;
    frame_box = {(box->x_min - frame.cx) / frame.scale - margin,
                 (box->x_max - frame.cx) / frame.scale + margin,
                 (box->y_min - frame.cy) / frame.scale - margin,
                 (box->y_max - frame.cy) / frame.scale + margin};
  }
  const ConicBox* fbox = box ? &frame_box : nullptr;
  Sym3 sp = matrix_of(p), sq = matrix_of(q);
  double detp = pp.det, detq = pq.det;
  if (std::abs(detp) > std::abs(detq)) {  // q: the less degenerate one
    std::swap(p, q);
    std::swap(sp, sq);
    std::swap(detp, detq);
  }
  Collector found;
  constexpr double kDegenerate = 1e-13;
  if (std::abs(detq) <= kDegenerate) {
    // Both degenerate: split q itself and intersect its lines with p.
    intersect_degenerate(sq, sp, p, fbox, found);
  } else {
    // det(P + λQ) = detq λ³ + c2 λ² + c1 λ + detp.
    const double d1 = det3(matrix_of(sum(p, q, 1))), dm1 = det3(matrix_of(sum(p, q, -1)));
    const double c2 = 0.5 * (d1 + dm1) - detp;
    const double c1 = 0.5 * (d1 - dm1) - detq;
    double roots[3];
    const int n = solve_cubic(detq, c2, c1, detp, roots);
    // Prefer the member that splits into two well-separated real lines: largest −B_ii of its
    // normalised adjugate (B = −ppᵀ for real lines, +ppᵀ for complex ones).
    int best = 0;
    double best_score = -HUGE_VAL;
    Sym3 best_member{};
    for (int k = 0; k < n; ++k) {
      const Sym3 dk = matrix_of(sum(p, q, roots[k]));
      if (n == 1) {  // the only real member
        const double m = max_abs(dk);
        if (m == 0) break;
        best_score = 0;
        best_member = dk;
        for (auto& row : best_member.m)
          for (double& v : row) v *= 1 / m;
        break;
      }
      const double m = max_abs(dk);
      if (m == 0) continue;
      // Diagonal of the adjugate (all the score needs).
      const auto& d = dk.m;
      const double diag[3] = {d[1][1] * d[2][2] - d[1][2] * d[1][2],
                              d[0][0] * d[2][2] - d[0][2] * d[0][2],
                              d[0][0] * d[1][1] - d[0][1] * d[0][1]};
      int i = 0;
      for (int j = 1; j < 3; ++j)
        if (std::abs(diag[j]) > std::abs(diag[i])) i = j;
      const double inv_m2 = 1 / (m * m);
      double score = -diag[i] * inv_m2;
      if (std::abs(diag[i]) * inv_m2 <= 1e-10) score = 0;  // double line: real, no separation
      if (score > best_score) {
        best_score = score;
        best = k;
        best_member = dk;
        const double inv_m = 1 / m;
        for (auto& row : best_member.m)
          for (double& v : row) v *= inv_m;
      }
    }
    (void)best;
    if (best_score == -HUGE_VAL) return result;
    intersect_degenerate(best_member, sq, q, fbox, found);
  }
  result.infinite = found.infinite;
  // Filter by the box, polish, check, merge duplicates.
  for (int k = 0; k < found.n; ++k) {
    if (box && !frame_box.contains(found.pts[k].x, found.pts[k].y)) {
      ++result.outside_box;
      continue;
    }
    Vec2 x = found.pts[k];
    if (!polish(p, q, x)) continue;
    const Vec2 out{frame.cx + frame.scale * x.x, frame.cy + frame.scale * x.y};
    if (box && !box->contains(out.x, out.y)) continue;
    bool duplicate = false;
    for (int j = 0; j < result.count; ++j) {
      const Vec2& y = result.points[static_cast<std::size_t>(j)];
      const double tol = 1e-7 * frame.scale * std::max(1.0, (std::abs(x.x) + std::abs(x.y)));
      if (std::abs(out.x - y.x) + std::abs(out.y - y.y) <= tol) {
        duplicate = true;
        break;
      }
    }
    if (duplicate || result.count == ConicIntersection::kMaxPoints) continue;
    result.points[static_cast<std::size_t>(result.count++)] = out;
  }
  return result;
}

}  // namespace startrail
