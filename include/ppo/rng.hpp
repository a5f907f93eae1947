/// \file
/// The one random-number generator of ppo: xoshiro256++ with a 256-bit state that a checkpoint can
/// store, seeded through splitmix64. Same seed, same stream, on every platform (no std distributions,
/// whose output is implementation-defined).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace ppo {

/// splitmix64 step: a well-mixed 64-bit hash of \p x (used to seed and to derive sub-streams).
inline std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Derives a seed for stream \p stream of \p seed (environment k, episode e, ...), independent of
/// how many other streams exist.
inline std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t stream) {
  return splitmix64(splitmix64(seed) ^ splitmix64(stream + 0x632BE59BD9B4E019ull));
}

/// xoshiro256++ (Blackman & Vigna): fast, 2^256 − 1 period, explicit state.
class Rng {
 public:
  /// Seeds the four state words from splitmix64(\p seed).
  explicit Rng(std::uint64_t seed = 0) { reseed(seed); }

  /// Restarts the stream from \p seed.
  void reseed(std::uint64_t seed) {
    for (std::size_t i = 0; i < s_.size(); ++i) s_[i] = splitmix64(seed + 0x9E3779B97F4A7C15ull * i);
    if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0) s_[0] = 1;
  }

  /// Next 64 random bits.
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[0] + s_[3], 23) + s_[0];
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform double in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform double in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [0, n) (n > 0), by Lemire's multiply-shift (bias below 2^-64·n).
  std::uint64_t below(std::uint64_t n) {
    return static_cast<std::uint64_t>((static_cast<unsigned __int128>(next()) * n) >> 64);
  }
  /// Standard normal sample (Box–Muller, one value per call, no hidden cache: the state is all).
  double normal() {
    const double u1 = (static_cast<double>(next() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

  /// The full generator state (for checkpoints).
  const std::array<std::uint64_t, 4>& state() const { return s_; }
  /// Restores a state from state(); an all-zero state is invalid and replaced by a fixed one.
  void set_state(const std::array<std::uint64_t, 4>& s) {
    s_ = s;
    if ((s_[0] | s_[1] | s_[2] | s_[3]) == 0) s_[0] = 1;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<std::uint64_t, 4> s_{};
};

}  // namespace ppo
