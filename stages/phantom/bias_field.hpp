// BiasField: a smooth multiplicative intensity bias, as the receive-coil sensitivity of an MR
// scanner makes: factor(x) = 1 + amplitude * g(q), where q in [-1, 1]^3 is the LPS position
// normalised to the volume's box and g is a second-order polynomial in q (the three linear terms,
// the three cross terms, and the Chebyshev T2(q_a) = 2 q_a^2 - 1 terms) with random coefficients
// from the seed, divided by the sum of their magnitudes, so |g| <= 1 and the factor stays within
// [1 - amplitude, 1 + amplitude] over the box.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace endoproto {

class BiasField {
 public:
  BiasField(double amplitude, std::uint64_t seed, const Eigen::Vector3d& box_lo_mm, const Eigen::Vector3d& box_hi_mm);
  double factor(const Eigen::Vector3d& x_mm) const;
  double amplitude() const { return amplitude_; }

 private:
  double amplitude_;
  std::array<double, 9> coefficient_{};
  Eigen::Vector3d centre_, inverse_half_extent_;
};

}  // namespace endoproto
