#pragma once
// Plane conics A x² + B xy + C y² + D x + E y + F = 0 and all real intersections of two.
//
// Method (the pencil of conics): the conics P and Q meet exactly where P and any member
// D = P + λ Q of their pencil meet Q. The cubic det(P + λ Q) = 0 always has a real root; its
// member is degenerate (a pair of lines, or a double line), which is split into its lines
// (the adjugate gives their common point, a skew-symmetric correction makes the matrix rank
// one); each real line is intersected with Q by a quadratic in the line parameter. Every
// point is polished by Newton steps on (P, Q) and duplicates are merged. Nothing is a local
// search from a starting guess, so no root is missed.
//
// Conditioning: pixel-scale coefficients (x ≈ 1000, a ≈ 1e-10) are hopeless in raw form, so
// intersect_conics works in a frame u = (x − centre) / scale chosen by the caller (e.g. the
// image centre and half-size), with each conic scaled to unit largest coefficient; results
// are returned in the original coordinates. Tolerances below are relative to that frame.
//
// Special cases: tangency (a double point) is reported once; parallel or disjoint conics give
// no point; coincident conics, or conics sharing a whole line (degenerate line pairs), have
// infinitely many common points: `infinite` is set and `count` holds only isolated points
// found off the shared curve (usually none).
#include <array>

namespace startrail {

struct Vec2 {
  double x = 0, y = 0;
};

// Optional region of interest, in the coordinates of the conics: only intersections inside
// it are polished and reported (a speed-up when only nearby points matter, e.g. the
// candidates within ε of a star point).
struct ConicBox {
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;
  bool contains(double x, double y) const {
    return x >= x_min && x <= x_max && y >= y_min && y <= y_max;
  }
};

struct Conic {
  double a = 0, b = 0, c = 0, d = 0, e = 0, f = 0;  // A, B, C, D, E, F

  double operator()(double x, double y) const {
    return a * x * x + b * x * y + c * y * y + d * x + e * y + f;
  }
  // The same point set in coordinates u = (x − cx) / s, v = (y − cy) / s.
  Conic in_frame(double cx, double cy, double s) const;
  // Largest absolute coefficient (0 for the zero "conic").
  double max_abs() const;
  // False when the curve certainly has no point in the box: |f| at the box centre exceeds
  // the largest change of f over the box (exact bound for a quadratic: gradient · half
  // diagonal + ½ ‖Hessian‖ · half diagonal²). True does not promise a point.
  bool may_cross(const ConicBox& box) const;
};

// Where the computation happens: u = (x − centre) / scale. The defaults (0, 0, 1) suit
// conics of unit scale; pass the image centre and half-size for pixel coordinates.
struct ConicFrame {
  double cx = 0, cy = 0;
  double scale = 1;
};

struct ConicIntersection {
  static constexpr int kMaxPoints = 4;
  std::array<Vec2, kMaxPoints> points{};  // the first `count` are the real intersections
  int count = 0;
  // The conics share a curve (coincident, or a common line): infinitely many points.
  bool infinite = false;
  // With a box: real points found outside it (neither polished nor reported). A lower
  // bound: lines of the degenerate pencil member that miss the box are not solved.
  int outside_box = 0;
};

// All real intersection points of p and q (at most 4), in the coordinates of p and q; with
// `box`, only those inside it. Points at infinity are not reported. A zero conic (all
// coefficients 0) is "everything": infinite. Never throws; NaN coefficients give count 0.
ConicIntersection intersect_conics(const Conic& p, const Conic& q, const ConicFrame& frame = {},
                                   const ConicBox* box = nullptr);

// The part of intersect_conics that depends on one conic only: the conic in the frame, scaled
// to unit largest coefficient, and its determinant. Prepare once, when one conic meets several
// others (the 15 pairs of six level sets).
struct PreparedConic {
  enum State { kFinite, kZero, kNonFinite };
  Conic unit;      // in the frame, largest |coefficient| = 1
  double det = 0;  // determinant of its symmetric 3 × 3 matrix
  State state = kFinite;
};
PreparedConic prepare_conic(const Conic& c, const ConicFrame& frame = {});
// intersect_conics on prepared conics (prepared with the same frame).
ConicIntersection intersect_prepared(const PreparedConic& p, const PreparedConic& q,
                                     const ConicFrame& frame = {}, const ConicBox* box = nullptr);

}  // namespace startrail
