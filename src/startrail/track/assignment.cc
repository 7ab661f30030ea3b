#include "startrail/track/assignment.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "startrail/core/error.h"

namespace startrail {
namespace {

// Hungarian algorithm on an n × m matrix with n <= m (every row gets a column).
// Returns row -> column.
std::vector<int> hungarian_rows_le_cols(const Eigen::MatrixXd& a) {
  const int n = static_cast<int>(a.rows()), m = static_cast<int>(a.cols());
  const double inf = std::numeric_limits<double>::infinity();
  // 1-based potentials and matching as in the textbook formulation; column 0 is a sentinel.
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0), minv(m + 1);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  std::vector<char> used(m + 1);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), inf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> row_to_col(n, -1);
  for (int j = 1; j <= m; ++j)
    if (p[j] != 0) row_to_col[p[j] - 1] = j - 1;
  return row_to_col;
}

}  // namespace

std::vector<int> solve_assignment(const Eigen::MatrixXd& cost, double pair_limit) {
  if (!std::isfinite(pair_limit))
    throw Error(fmt::format("solve_assignment: pair_limit must be finite, got {}", pair_limit));
  const Eigen::Index rows = cost.rows(), cols = cost.cols();
  std::vector<int> result(static_cast<std::size_t>(rows), -1);
  if (rows == 0 || cols == 0) return result;
  const bool transpose = rows > cols;
  Eigen::MatrixXd a = transpose ? Eigen::MatrixXd(cost.transpose()) : cost;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j)
      if (!std::isfinite(a(i, j)) || a(i, j) > pair_limit) a(i, j) = pair_limit;
  const std::vector<int> match = hungarian_rows_le_cols(a);
  for (std::size_t k = 0; k < match.size(); ++k) {
    const int c = match[k];
    if (c < 0) continue;
    const Eigen::Index r = static_cast<Eigen::Index>(k);
    if (!(a(r, c) < pair_limit)) continue;  // capped entry: stands for "not matched"
    if (transpose)
      result[static_cast<std::size_t>(c)] = static_cast<int>(k);
    else
      result[k] = c;
  }
  return result;
}

std::vector<int> solve_sparse_assignment(int rows, int cols,
                                         const std::vector<AssignmentEdge>& edges,
                                         double pair_limit) {
  if (rows < 0 || cols < 0) throw Error("solve_sparse_assignment: negative size");
  std::vector<int> result(static_cast<std::size_t>(rows), -1);
  // Union-find over rows [0, rows) and columns [rows, rows + cols).
  std::vector<int> parent(static_cast<std::size_t>(rows + cols));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  };
  for (const auto& e : edges) {
    if (e.row < 0 || e.row >= rows || e.col < 0 || e.col >= cols)
      throw Error(fmt::format("solve_sparse_assignment: edge ({}, {}) outside {} x {}", e.row,
                              e.col, rows, cols));
    if (!(e.cost < pair_limit)) continue;  // never worth making
    const int a = find(e.row), b = find(rows + e.col);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  // Group usable edges by component root (sorted by root, then edge order: deterministic).
  std::vector<std::pair<int, int>> keyed;  // (root, edge index)
  keyed.reserve(edges.size());
  for (std::size_t k = 0; k < edges.size(); ++k)
    if (edges[k].cost < pair_limit) keyed.emplace_back(find(edges[k].row), static_cast<int>(k));
  std::sort(keyed.begin(), keyed.end());
  std::vector<int> local_row(static_cast<std::size_t>(rows), -1),
      local_col(static_cast<std::size_t>(cols), -1);
  std::vector<int> row_ids, col_ids;
  for (std::size_t b = 0; b < keyed.size();) {
    std::size_t e_end = b;
    while (e_end < keyed.size() && keyed[e_end].first == keyed[b].first) ++e_end;
    if (e_end - b == 1) {  // one candidate pair: take it
      const auto& e = edges[static_cast<std::size_t>(keyed[b].second)];
      result[e.row] = e.col;
      b = e_end;
      continue;
    }
    row_ids.clear();
    col_ids.clear();
    for (std::size_t q = b; q < e_end; ++q) {
      const auto& e = edges[static_cast<std::size_t>(keyed[q].second)];
      if (local_row[e.row] < 0) {
        local_row[e.row] = static_cast<int>(row_ids.size());
        row_ids.push_back(e.row);
      }
      if (local_col[e.col] < 0) {
        local_col[e.col] = static_cast<int>(col_ids.size());
        col_ids.push_back(e.col);
      }
    }
    Eigen::MatrixXd c = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(row_ids.size()),
                                                  static_cast<Eigen::Index>(col_ids.size()),
                                                  std::numeric_limits<double>::infinity());
    for (std::size_t q = b; q < e_end; ++q) {
      const auto& e = edges[static_cast<std::size_t>(keyed[q].second)];
      double& slot = c(local_row[e.row], local_col[e.col]);
      slot = std::min(slot, e.cost);  // duplicate pairs: keep the cheaper
    }
    const std::vector<int> m = solve_assignment(c, pair_limit);
    for (std::size_t r = 0; r < m.size(); ++r)
      if (m[r] >= 0) result[row_ids[r]] = col_ids[m[r]];
    for (int r : row_ids) local_row[r] = -1;
    for (int col : col_ids) local_col[col] = -1;
    b = e_end;
  }
  return result;
}

}  // namespace startrail
