#include "startrail/simulate/psf_render.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "startrail/core/error.h"
#include "startrail/simulate/fast_random.h"

namespace startrail {
namespace {

// Pixel-integrated 1-D Gaussian weights for pixels lo..hi around centre c:
// w[i − lo] = ½ [erf((i + ½ − c)/(√2σ)) − erf((i − ½ − c)/(√2σ))].
void pixel_weights(double c, int lo, int hi, double inv_s2, std::vector<double>& w) {
  const int n = hi - lo + 1;
  w.resize(static_cast<std::size_t>(n));
  double prev = std::erf((lo - 0.5 - c) * inv_s2);
  for (int k = 0; k < n; ++k) {
    const double next = std::erf((lo + k + 0.5 - c) * inv_s2);
    w[static_cast<std::size_t>(k)] = 0.5 * (next - prev);
    prev = next;
  }
}

}  // namespace

StarStamp render_star_stamp(const std::vector<Eigen::Vector2d>& path, double flux,
                            const PsfRenderOptions& options, int width, int height) {
  if (path.empty()) throw Error("render_star_stamp: the star's path has no positions");
  if (!(options.sigma_px > 0) || !std::isfinite(options.sigma_px))
    throw Error(fmt::format("psf sigma: expected > 0 px, got {}", options.sigma_px));
  if (!(options.box_sigmas >= 3) || !std::isfinite(options.box_sigmas))
    throw Error(fmt::format("psf box: expected ≥ 3 sigma, got {}", options.box_sigmas));
  StarStamp st;
  const double h = options.box_sigmas * options.sigma_px + 0.5;
  double xmin = path[0].x(), xmax = xmin, ymin = path[0].y(), ymax = ymin;
  for (const auto& p : path) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()))
      throw Error("render_star_stamp: non-finite path position");
    xmin = std::min(xmin, p.x());
    xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
  // Reject before converting to int: the path may be far off the image.
  if (xmax + h < 0 || ymax + h < 0 || xmin - h > width - 1 || ymin - h > height - 1) return st;
  const int bx0 = std::max(0, static_cast<int>(std::ceil(xmin - h)));
  const int by0 = std::max(0, static_cast<int>(std::ceil(ymin - h)));
  const int bx1 = std::min(width - 1, static_cast<int>(std::floor(xmax + h)));
  const int by1 = std::min(height - 1, static_cast<int>(std::floor(ymax + h)));
  if (bx1 < bx0 || by1 < by0) return st;
  st.x0 = bx0;
  st.y0 = by0;
  st.nx = bx1 - bx0 + 1;
  st.ny = by1 - by0 + 1;
  std::vector<double> acc(static_cast<std::size_t>(st.nx) * st.ny, 0.0);
  const double inv_s2 = 1.0 / (std::sqrt(2.0) * options.sigma_px);
  const double w = flux / static_cast<double>(path.size());
  std::vector<double> wx, wy;
  for (const auto& p : path) {
    const int ix0 = std::max(bx0, static_cast<int>(std::ceil(p.x() - h)));
    const int ix1 = std::min(bx1, static_cast<int>(std::floor(p.x() + h)));
    const int iy0 = std::max(by0, static_cast<int>(std::ceil(p.y() - h)));
    const int iy1 = std::min(by1, static_cast<int>(std::floor(p.y() + h)));
    if (ix1 < ix0 || iy1 < iy0) continue;
    pixel_weights(p.x(), ix0, ix1, inv_s2, wx);
    pixel_weights(p.y(), iy0, iy1, inv_s2, wy);
    const int n = ix1 - ix0 + 1;
    for (int j = iy0; j <= iy1; ++j) {
      const double wyj = w * wy[static_cast<std::size_t>(j - iy0)];
      double* row = acc.data() + static_cast<std::size_t>(j - by0) * st.nx + (ix0 - bx0);
      for (int k = 0; k < n; ++k) row[k] += wyj * wx[static_cast<std::size_t>(k)];
    }
  }
  st.values.resize(acc.size());
  for (std::size_t i = 0; i < acc.size(); ++i) {
    st.values[i] = static_cast<float>(acc[i]);
    st.peak = std::max(st.peak, acc[i]);
    st.sum += acc[i];
  }
  return st;
}

void add_stamp(Image& image, const StarStamp& st) {
  if (st.nx == 0) return;
  if (st.x0 < 0 || st.y0 < 0 || st.x0 + st.nx > image.width || st.y0 + st.ny > image.height)
    throw Error("add_stamp: the stamp does not fit the image");
  for (int j = 0; j < st.ny; ++j) {
    float* dst = &image.at(st.x0, st.y0 + j);
    const float* src = st.values.data() + static_cast<std::size_t>(j) * st.nx;
    for (int i = 0; i < st.nx; ++i) dst[i] += src[i];
  }
}

std::vector<Eigen::Vector2d> straight_path(double x0, double y0, double x1, double y1,
                                           double max_step_px) {
  if (!(max_step_px > 0)) throw Error("straight_path: max_step_px must be > 0");
  const double len = std::hypot(x1 - x0, y1 - y0);
  const auto n = static_cast<std::size_t>(std::max(1.0, std::ceil(len / max_step_px)));
  std::vector<Eigen::Vector2d> path(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = (static_cast<double>(k) + 0.5) / static_cast<double>(n);
    path[k] = {x0 + t * (x1 - x0), y0 + t * (y1 - y0)};
  }
  return path;
}

Eigen::Vector2d SyntheticStar::mean_position() const {
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& p : path) m += p;
  return path.empty() ? m : Eigen::Vector2d(m / static_cast<double>(path.size()));
}

Image render_stars(int width, int height, const std::vector<SyntheticStar>& stars,
                   double psf_sigma_px, const SyntheticNoise& noise) {
  if (width <= 0 || height <= 0)
    throw Error(fmt::format("render_stars: size must be positive, got {} x {}", width, height));
  if (noise.gaussian_sigma < 0 || !std::isfinite(noise.gaussian_sigma) ||
      !std::isfinite(noise.background))
    throw Error("render_stars: noise sigma must be ≥ 0 and background finite");
  Image img(width, height, 0.0f);
  PsfRenderOptions opt;
  opt.sigma_px = psf_sigma_px;
  for (const auto& s : stars) add_stamp(img, render_star_stamp(s.path, s.flux, opt, width, height));
  FastRng rng(noise.seed, 0);
  for (float& v : img.data) {
    double x = v + noise.background;
    if (noise.poisson) x = static_cast<double>(rng.poisson(std::max(0.0, x)));
    if (noise.gaussian_sigma > 0) x += noise.gaussian_sigma * rng.normal();
    if (noise.quantize) x = std::clamp(std::floor(x + 0.5), 0.0, 65535.0);
    v = static_cast<float>(x);
  }
  return img;
}

}  // namespace startrail
