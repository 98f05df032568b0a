// engine/random.h — the engine's one seedable random generator (docs/ARCHITECTURE.md §3 "Randomness").
//
// xoshiro256** (Blackman & Vigna, 2018) seeded through splitmix64, so that any 64-bit seed, even 0,
// gives a well-mixed state. A (seed, stream) pair names an independent sequence: sample i of a batch
// uses stream i and therefore draws exactly what the same seed run alone with stream i draws. Every
// draw is a pure function of the state, so results never depend on threads; give each thread its
// own Rng (stream) rather than sharing one.
#pragma once

#include <cstdint>

namespace stacom {

class Rng {
 public:
  explicit Rng(uint64_t seed, uint64_t stream = 0);

  uint64_t next_u64();
  // Uniform in [0, 1) with 53 random bits (double) or 24 random bits (float).
  double uniform();
  float uniform_f32();
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n), unbiased (rejection on the low product word, Lemire 2019). n > 0.
  uint64_t below(uint64_t n);
  // Standard normal N(0, 1) by the Box–Muller transform; draws come in pairs, the second is cached.
  double normal();

 private:
  uint64_t s_[4];
  double cached_normal_ = 0.0;
  bool has_cached_normal_ = false;
};

}  // namespace stacom
