// Counter-based random numbers: the value for item n depends only on (seed, n), never on the
// order of generation, so a volume is identical whatever the number of threads. Normal deviates
// come from our own Box-Muller transform, not from std::normal_distribution, whose output the C++
// standard leaves to each library.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace endoproto {

// The splitmix64 output function (Steele, Lea, Flood 2014): a bijective 64-bit mixer.
inline std::uint64_t splitmix64_mix(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// A stream key for one seed and one purpose (different `stream` values give unrelated streams).
inline std::uint64_t counter_key(std::uint64_t seed, std::uint64_t stream) {
  return splitmix64_mix(splitmix64_mix(seed) ^ (stream * 0xd1b54a32d192ed03ULL));
}

// 64 random bits for counter n: the n-th output of a splitmix64 generator started at `key`.
inline std::uint64_t counter_bits(std::uint64_t key, std::uint64_t n) {
  return splitmix64_mix(key + (n + 1) * 0x9e3779b97f4a7c15ULL);
}

// Uniform in [0, 1) with 53 random bits.
inline double unit_interval(std::uint64_t bits) { return double(bits >> 11) * 0x1.0p-53; }

// Two independent standard normal deviates for counter n (Box-Muller on counters 2n, 2n+1).
inline void normal_pair(std::uint64_t key, std::uint64_t n, double& z0, double& z1) {
  const double u1 = (double(counter_bits(key, 2 * n) >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]: log is finite
  const double u2 = unit_interval(counter_bits(key, 2 * n + 1));
  const double radius = std::sqrt(-2.0 * std::log(u1));
  const double angle = 2.0 * std::numbers::pi * u2;
  z0 = radius * std::cos(angle);
  z1 = radius * std::sin(angle);
}

}  // namespace endoproto
