// Counter-based random streams for the genetic algorithm.
//
// Every random decision of a run is drawn from a stream that is a pure function of
// (seed, generation, individual index, purpose): no stream is shared between individuals, so the
// result of a run does not depend on how many threads evaluate it nor on their order.
// The generator is splitmix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number
// generators", OOPSLA 2014): a 64-bit counter advanced by the golden-ratio increment and passed
// through a bijective mixer; it passes BigCrush and is cheap to seed from several keys.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace endoproto {

// The splitmix64 output mixer (a bijection of 64-bit words).
constexpr std::uint64_t splitmix64_mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// What a stream is used for, so that two uses by the same individual never share numbers.
enum class StreamPurpose : std::uint64_t {
  Initialise = 1,  // drawing an initial genome
  Breed = 2,       // selection, crossover and mutation making one offspring
  Evaluate = 3,    // randomness inside an objective (levels with noise or random tasks)
  Baseline = 4,    // random-search baselines and benchmarks
  Test = 5,
};

class RandomStream {
 public:
  static constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ull;

  explicit RandomStream(std::uint64_t state) : state_(state) {}
  RandomStream(std::uint64_t seed, std::uint64_t generation, std::uint64_t index, StreamPurpose purpose)
      : state_(key(seed, generation, index, static_cast<std::uint64_t>(purpose))) {}

  // Derives a stream start from several keys: each key is folded in through the mixer, so
  // neighbouring keys give unrelated streams.
  static constexpr std::uint64_t key(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
    std::uint64_t s = splitmix64_mix(seed + kGolden);
    s = splitmix64_mix(s ^ (a + 2 * kGolden));
    s = splitmix64_mix(s ^ (b + 3 * kGolden));
    return splitmix64_mix(s ^ (c + 4 * kGolden));
  }

  std::uint64_t next_u64() {
    state_ += kGolden;
    return splitmix64_mix(state_);
  }

  // Uniform in [0, 1), 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

  // Uniform integer in [lo, hi] (inclusive), without modulo bias (Lemire's multiply-and-reject).
  long uniform_int(long lo, long hi) {
    const std::uint64_t range = static_cast<std::uint64_t>(hi - lo) + 1;
    if (range == 0) return static_cast<long>(next_u64());  // the full 64-bit range
    std::uint64_t x = next_u64();
    __uint128_t m = static_cast<__uint128_t>(x) * range;
    std::uint64_t low = static_cast<std::uint64_t>(m);
    if (low < range) {
      const std::uint64_t threshold = (0 - range) % range;
      while (low < threshold) {
        x = next_u64();
        m = static_cast<__uint128_t>(x) * range;
        low = static_cast<std::uint64_t>(m);
      }
    }
    return lo + static_cast<long>(m >> 64);
  }

  bool bernoulli(double p) { return uniform() < p; }

  // Standard normal (Box-Muller; one value per call keeps the stream position simple).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]: log stays finite
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  std::uint64_t state_;
};

}  // namespace endoproto
