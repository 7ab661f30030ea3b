#pragma once
// A small Levenberg–Marquardt least-squares solver shared by the Gaussian and streak fits.
// The problem supplies weighted residuals r = (data − model)/s and the weighted model
// Jacobian J = (∂model/∂p)/s; the solver minimises χ² = ‖r‖².
#include <Eigen/Dense>
#include <cmath>

namespace startrail {

struct LmResult {
  Eigen::VectorXd params;
  Eigen::MatrixXd jtj;  // JᵀJ at the solution (inverse = covariance when s are the true σ)
  double chi2 = 0;
  int iterations = 0;
  bool converged = false;
};

// problem(p, r, J) fills r (and J when non-null) and returns false for an invalid p (e.g.
// σ <= 0), which the solver treats as a rejected step. converged_step(delta) decides
// convergence from the accepted step.
template <class Problem, class StepTest>
LmResult levenberg_marquardt(Problem&& problem, Eigen::VectorXd p, int max_iterations,
                             StepTest&& converged_step) {
  LmResult out;
  const Eigen::Index n = p.size();
  Eigen::VectorXd r, r_trial;
  Eigen::MatrixXd J, J_trial;
  if (!problem(p, r, &J)) {
    out.params = p;
    return out;
  }
  double chi2 = r.squaredNorm();
  double lambda = 1e-3;
  for (int it = 0; it < max_iterations; ++it) {
    out.iterations = it + 1;
    Eigen::MatrixXd A = J.transpose() * J;
    Eigen::VectorXd g = J.transpose() * r;
    bool accepted = false;
    for (int tries = 0; tries < 12 && !accepted; ++tries) {
      Eigen::MatrixXd Ad = A;
      for (Eigen::Index i = 0; i < n; ++i) Ad(i, i) += lambda * std::max(A(i, i), 1e-12);
      Eigen::VectorXd delta = Ad.ldlt().solve(g);
      if (!delta.allFinite()) {
        lambda *= 10;
        continue;
      }
      Eigen::VectorXd p_trial = p + delta;
      if (problem(p_trial, r_trial, &J_trial)) {
        const double chi2_trial = r_trial.squaredNorm();
        if (std::isfinite(chi2_trial) && chi2_trial <= chi2) {
          accepted = true;
          const bool done = converged_step(delta) || chi2 - chi2_trial < 1e-10 * chi2;
          p = p_trial;
          r.swap(r_trial);
          J.swap(J_trial);
          chi2 = chi2_trial;
          lambda = std::max(lambda * 0.3, 1e-9);
          if (done) {
            out.converged = true;
            break;
          }
          continue;
        }
      }
      lambda *= 10;
    }
    if (out.converged) break;
    if (!accepted) {  // no downhill step left: at a minimum to numerical precision
      out.converged = true;
      break;
    }
  }
  out.params = p;
  out.jtj = J.transpose() * J;
  out.chi2 = chi2;
  return out;
}

}  // namespace startrail
