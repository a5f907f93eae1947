/// \file
/// SplitMix64: the library's one portable seeded generator (no std distributions, so the same seed
/// gives the same numbers on every platform and standard library).
#pragma once

#include <cstdint>

namespace fabrics {

/// Sebastiano Vigna's splitmix64 stream: 64 well-mixed bits per call, uniform doubles from the top 53.
class SplitMix64 {
 public:
  /// Stream for \p seed.
  explicit SplitMix64(std::uint64_t seed) : s_(seed) {}
  /// Next 64 random bits.
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi].
  int integer(int lo, int hi) { return lo + static_cast<int>(uniform() * (hi - lo + 1)); }

 private:
  std::uint64_t s_;
};

}  // namespace fabrics
