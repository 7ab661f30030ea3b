#pragma once
// Fast random numbers for per-pixel noise (a 1024 × 1024 frame needs millions of draws):
// xoshiro256+ uniforms, a 256-layer Ziggurat for standard normals (Marsaglia & Tsang 2000)
// and exact Poisson variates (inversion for small means, Hörmann's PTRS transformed
// rejection for larger ones). Deterministic: a FastRng is seeded from make_rng(seed, stream),
// so the same (seed, stream) gives the same sequence on every machine.
#include <cstdint>
#include <vector>

#include "startrail/core/random.h"

namespace startrail {

class FastRng {
 public:
  // State from make_rng(seed, stream) (SplitMix-mixed), never all-zero.
  FastRng(std::uint64_t seed, std::uint64_t stream);

  std::uint64_t next() {
    const std::uint64_t result = s_[0] + s_[3];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = (s_[3] << 45) | (s_[3] >> 19);
    return result;
  }
  // Uniform in [0, 1), 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  // Uniform in (0, 1], never 0 (safe for log).
  double uniform_pos() { return static_cast<double>((next() >> 11) + 1) * 0x1.0p-53; }
  // Standard normal N(0, 1) by the Ziggurat method.
  double normal();
  // Poisson variate of mean `mean` (≥ 0); exact for every mean.
  std::int64_t poisson(double mean);

 private:
  double normal_tail(bool negative);
  std::uint64_t s_[4];
};

// Poisson sampler for one fixed mean by table inversion with a guide table: one uniform
// and on average about one comparison per draw. Used for the background of all pixels.
class PoissonTable {
 public:
  explicit PoissonTable(double mean);
  std::int64_t sample(FastRng& rng) const;
  double mean() const { return mean_; }

 private:
  double mean_ = 0;
  std::int64_t first_ = 0;   // value of cdf_[0]
  std::vector<double> cdf_;  // P(X ≤ first_ + i)
  std::vector<std::uint32_t> guide_;
};

}  // namespace startrail
