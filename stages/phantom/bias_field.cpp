#include "stages/phantom/bias_field.hpp"

#include <cmath>
#include <random>

namespace endoproto {

BiasField::BiasField(double amplitude, std::uint64_t seed, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi)
    : amplitude_(amplitude), centre_(0.5 * (lo + hi)) {
  for (int a = 0; a < 3; ++a) {
    const double half = 0.5 * (hi[a] - lo[a]);
    inverse_half_extent_[a] = half > 0.0 ? 1.0 / half : 0.0;
  }
  // mt19937_64's raw output is fixed by the C++ standard; the conversion to [-1, 1] is ours.
  std::mt19937_64 engine(seed ^ 0x6a09e667f3bcc909ULL);
  double sum = 0.0;
  for (double& c : coefficient_) {
    c = 2.0 * (double(engine() >> 11) * 0x1.0p-53) - 1.0;
    sum += std::abs(c);
  }
  if (sum > 0.0)
    for (double& c : coefficient_) c /= sum;
}

double BiasField::factor(const Eigen::Vector3d& x) const {
  if (amplitude_ == 0.0) return 1.0;
  const Eigen::Vector3d q = ((x - centre_).cwiseProduct(inverse_half_extent_)).cwiseMax(-1.0).cwiseMin(1.0);
  const double g = coefficient_[0] * q.x() + coefficient_[1] * q.y() + coefficient_[2] * q.z() +
                   coefficient_[3] * q.x() * q.y() + coefficient_[4] * q.y() * q.z() +
                   coefficient_[5] * q.x() * q.z() + coefficient_[6] * (2.0 * q.x() * q.x() - 1.0) +
                   coefficient_[7] * (2.0 * q.y() * q.y() - 1.0) + coefficient_[8] * (2.0 * q.z() * q.z() - 1.0);
  return 1.0 + amplitude_ * g;
}

}  // namespace endoproto
