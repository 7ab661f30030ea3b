#pragma once
// Seeded randomness. Every random step derives its own stream from (seed, stream id), so
// results do not depend on thread scheduling or the order in which frames are processed.
#include <cstdint>
#include <random>

namespace startrail {

// SplitMix64 finaliser: a well-mixed 64-bit hash of x.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Independent generator for stream `stream` of seed `seed` (e.g. one per frame).
inline std::mt19937_64 make_rng(std::uint64_t seed, std::uint64_t stream = 0) {
  return std::mt19937_64(mix64(seed ^ mix64(stream + 0x5EEDull)));
}

}  // namespace startrail
