#include "startrail/simulate/fast_random.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace startrail {
namespace {

// 256-layer Ziggurat for the half-normal density f(x) = exp(−x²/2) (Marsaglia & Tsang,
// J. Stat. Softw. 5(8), 2000): r is the start of the tail, v the area of every layer.
constexpr int kLayers = 256;
constexpr double kR = 3.6541528853610088;
constexpr double kV = 4.92867323399e-3;

struct ZigguratTables {
  std::array<double, kLayers + 1> x{};  // layer i spans [0, x[i]] at heights [f[i], f[i+1]]
  std::array<double, kLayers + 1> f{};
  ZigguratTables() {
    auto dens = [](double t) { return std::exp(-0.5 * t * t); };
    x[0] = kV / dens(kR);
    x[1] = kR;
    for (int i = 1; i < kLayers - 1; ++i) {
      double arg = kV / x[i] + dens(x[i]);
      x[i + 1] = arg >= 1.0 ? 0.0 : std::sqrt(-2.0 * std::log(arg));
    }
    x[kLayers] = 0.0;
    for (int i = 0; i <= kLayers; ++i) f[i] = dens(x[i]);
  }
};

const ZigguratTables& tables() {
  static const ZigguratTables t;
  return t;
}

}  // namespace

FastRng::FastRng(std::uint64_t seed, std::uint64_t stream) {
  std::mt19937_64 init = make_rng(seed, stream);
  for (auto& s : s_) s = mix64(init());
  if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0) s_[0] = 0x9E3779B97F4A7C15ull;
}

double FastRng::normal_tail(bool negative) {
  double a, b;
  do {
    a = -std::log(uniform_pos()) / kR;
    b = -std::log(uniform_pos());
  } while (b + b < a * a);
  return negative ? -(kR + a) : kR + a;
}

double FastRng::normal() {
  const ZigguratTables& t = tables();
  for (;;) {
    const std::uint64_t u = next();
    const int i = static_cast<int>(u & 0xFF);
    const bool negative = (u & 0x100) != 0;
    const double x = static_cast<double>(u >> 11) * 0x1.0p-53 * t.x[i];
    if (x < t.x[i + 1]) return negative ? -x : x;
    if (i == 0) return normal_tail(negative);
    const double y = t.f[i] + uniform() * (t.f[i + 1] - t.f[i]);
    if (y < std::exp(-0.5 * x * x)) return negative ? -x : x;
  }
}

std::int64_t FastRng::poisson(double mean) {
  if (!(mean > 0)) return 0;
  if (mean < 10.0) {
    // Inversion by sequential search: about mean + 1 steps.
    double p = std::exp(-mean);
    double cdf = p;
    const double u = uniform();
    std::int64_t k = 0;
    while (u > cdf && k < 1000) {
      ++k;
      p *= mean / static_cast<double>(k);
      cdf += p;
    }
    return k;
  }
  // PTRS, transformed rejection with squeeze (W. Hörmann, Insurance: Mathematics and
  // Economics 12, 1993), exact for mean ≥ 10.
  const double smu = std::sqrt(mean);
  const double b = 0.931 + 2.53 * smu;
  const double a = -0.059 + 0.02483 * b;
  const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
  const double vr = 0.9277 - 3.6224 / (b - 2.0);
  const double log_mean = std::log(mean);
  for (;;) {
    const double u = uniform() - 0.5;
    const double v = uniform_pos();
    const double us = 0.5 - std::fabs(u);
    const double kd = std::floor((2.0 * a / us + b) * u + mean + 0.43);
    if (us >= 0.07 && v <= vr) return static_cast<std::int64_t>(kd);
    if (kd < 0 || (us < 0.013 && v > us)) continue;
    if (std::log(v) + std::log(inv_alpha) - std::log(a / (us * us) + b) <=
        -mean + kd * log_mean - std::lgamma(kd + 1.0))
      return static_cast<std::int64_t>(kd);
  }
}

PoissonTable::PoissonTable(double mean) : mean_(mean) {
  if (!(mean > 0)) {
    cdf_ = {1.0};
    guide_ = {0};
    return;
  }
  const double s = std::sqrt(mean);
  first_ = static_cast<std::int64_t>(std::max(0.0, std::floor(mean - 12.0 * s - 10.0)));
  const auto last = static_cast<std::int64_t>(std::ceil(mean + 12.0 * s + 20.0));
  const double log_mean = std::log(mean);
  double acc = 0;
  for (std::int64_t k = first_; k <= last; ++k) {
    const double kd = static_cast<double>(k);
    acc += std::exp(-mean + kd * log_mean - std::lgamma(kd + 1.0));
    cdf_.push_back(acc);
  }
  for (double& c : cdf_) c /= acc;  // the mass outside [first_, last] is < 1e-25
  cdf_.back() = 1.0;
  const std::size_t g = cdf_.size();
  guide_.resize(g);
  std::size_t i = 0;
  for (std::size_t j = 0; j < g; ++j) {
    const double level = static_cast<double>(j) / static_cast<double>(g);
    while (cdf_[i] < level) ++i;
    guide_[j] = static_cast<std::uint32_t>(i);
  }
}

std::int64_t PoissonTable::sample(FastRng& rng) const {
  const double u = rng.uniform();
  std::size_t i = guide_[static_cast<std::size_t>(u * static_cast<double>(guide_.size()))];
  while (cdf_[i] < u) ++i;
  return first_ + static_cast<std::int64_t>(i);
}

}  // namespace startrail
