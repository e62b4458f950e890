#pragma once
// Seed derivation shared by sampling and evaluation (plain C++).

#include <cstdint>
#include <random>

namespace mmst {

/// Decorrelates (seed, index) pairs (splitmix64), e.g. one seed per agent of a batch.
inline uint64_t DeriveSeed(uint64_t seed, uint64_t index) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (index + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// A seed for work the caller did not seed (one entropy read per thread, then a fast generator).
inline uint64_t FreshSeed() {
  thread_local std::mt19937_64 entropy{std::random_device{}()};
  return entropy();
}

}  // namespace mmst
