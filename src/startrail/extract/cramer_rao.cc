#include "startrail/extract/cramer_rao.h"

#include <cmath>

#include "startrail/core/error.h"

namespace startrail {

Eigen::MatrixXd fisher_information(const PixelMeanModel& model, const Eigen::VectorXd& params,
                                   const Eigen::VectorXd& pixel_variance,
                                   const Eigen::VectorXd& steps) {
  if (steps.size() != params.size())
    throw Error("fisher_information: steps and params differ in size");
  const Eigen::Index np = params.size();
  Eigen::MatrixXd D;  // pixels × params
  for (Eigen::Index j = 0; j < np; ++j) {
    Eigen::VectorXd p = params, q = params;
    p[j] += steps[j];
    q[j] -= steps[j];
    Eigen::VectorXd d = (model(p) - model(q)) / (2 * steps[j]);
    if (j == 0) {
      if (d.size() != pixel_variance.size())
        throw Error("fisher_information: model and variance differ in pixel count");
      D.resize(d.size(), np);
    }
    D.col(j) = d;
  }
  if ((pixel_variance.array() <= 0).any())
    throw Error("fisher_information: pixel variances must be > 0");
  Eigen::MatrixXd Dw = D.array().colwise() / pixel_variance.array();
  return D.transpose() * Dw;
}

Eigen::MatrixXd cramer_rao_bound(const PixelMeanModel& model, const Eigen::VectorXd& params,
                                 const Eigen::VectorXd& pixel_variance,
                                 const Eigen::VectorXd& steps) {
  Eigen::MatrixXd F = fisher_information(model, params, pixel_variance, steps);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(F);
  if (!lu.isInvertible()) throw Error("cramer_rao_bound: singular Fisher information");
  return lu.inverse();
}

double crb_gaussian_approx(double flux, double psf_sigma, double background_sigma) {
  const double s2 = psf_sigma * psf_sigma;
  return std::sqrt(s2 / flux +
                   8 * M_PI * s2 * s2 * background_sigma * background_sigma / (flux * flux));
}

}  // namespace startrail
