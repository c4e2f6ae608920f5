// specified random numbers, bit-identical across compilers and
// standard libraries (std::normal_distribution and std::uniform_*_distribution
// are implementation-defined, so they are not used).
//
//   splitmix64 (Steele, Lea, Flood 2014; Vigna's reference splitmix64.c):
//     state += 0x9E3779B97F4A7C15;
//     z = state; z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9;
//     z = (z ^ (z >> 27)) * 0x94D049BB133111EB;  return z ^ (z >> 31).
//   derive_seed(seed, i) = output i (0-based) of splitmix64 started at seed,
//     in O(1): mix(seed + (i + 1) 0x9E3779B97F4A7C15). A Monte Carlo sample i
// re-runs by itself from (seed, i).
//   Rng: xoshiro256** 1.0 (Blackman, Vigna 2018), its 256-bit state the first
//     four splitmix64 outputs of the seed (the authors' recommendation).
//   uniform() = (next() >> 11) 2^-53, in [0, 1).
//   normal(): Marsaglia's polar method on u, v = 2 uniform() - 1 (rejected
//     until 0 < s = u^2 + v^2 < 1), u sqrt(-2 ln s / s); the second variate
//     v sqrt(-2 ln s / s) is kept for the next call. It needs only sqrt
//     (IEEE, exact rounding) and log (glibc's is correctly rounded).
#pragma once

#include <cstdint>

namespace capture {

/// One splitmix64 step on `state` (advanced in place): the next output.
std::uint64_t splitmix64(std::uint64_t& state);
/// The sub-seed of sample `index` of a seeded set: splitmix64's output number `index` from `seed`.
std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t index);

/// xoshiro256** with its own normal sampler. Allocates nothing.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) { reseed(seed); }
  void reseed(std::uint64_t seed);
  std::uint64_t next();
  double uniform();  ///< [0, 1), 53 bits
  double normal();   ///< N(0, 1)

 private:
  std::uint64_t s_[4]{};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace capture
