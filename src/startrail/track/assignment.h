#pragma once
// Optimal one-to-one assignment (linear sum assignment) for data association.
//
// Problem: rows (tracks) and columns (detections), cost c(i, j) >= 0 for allowed pairs.
// A pair is worth making only when its cost is below `pair_limit` (in tracking terms:
// pair_limit = cost of a missed track + cost of an unexplained detection). The solvers
// choose a matching M (each row and column used at most once) that minimises
//     sum over (i, j) in M of (c(i, j) - pair_limit),
// i.e. they make as many cheap pairs as possible and never a pair with cost >= pair_limit.
// This is the classic augmented problem solved exactly by capping costs at pair_limit and
// running the Hungarian (Kuhn–Munkres, shortest augmenting path with potentials) algorithm
// on the rectangular matrix: O(n² m) for n = min(rows, cols), m = max(rows, cols).
// Ties are broken deterministically (lowest index first), so results are reproducible.
#include <Eigen/Core>
#include <vector>

namespace startrail {

// Dense form: cost is rows × cols; non-finite entries (e.g. +inf) mark forbidden pairs.
// Returns for each row the matched column, or -1.
std::vector<int> solve_assignment(const Eigen::MatrixXd& cost, double pair_limit);

// Sparse form for gated association: only the listed (row, col) pairs are allowed. The
// problem is split into connected components of the pair graph and each is solved densely
// (exactly the same optimum, much faster when most tracks have one candidate).
struct AssignmentEdge {
  int row = 0;
  int col = 0;
  double cost = 0;
};
std::vector<int> solve_sparse_assignment(int rows, int cols,
                                         const std::vector<AssignmentEdge>& edges,
                                         double pair_limit);

}  // namespace startrail
