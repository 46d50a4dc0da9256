#include "stages/optimise/phantom_trajectories.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace endoproto {

std::vector<Eigen::Vector3d> straight_points(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double step) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i <= n; ++i) p.push_back(a + (b - a) * (double(i) / n));
  return p;
}

Trajectory straight_trajectory(double length_mm, double step_mm) {
  const Eigen::Vector3d a(10, -20, 30);
  auto p = straight_points(a, a + length_mm * Eigen::Vector3d(0.6, 0, 0.8), step_mm);
  const int last = static_cast<int>(p.size()) - 1;
  return make_trajectory(std::move(p), last, "straight");
}

Trajectory helix_trajectory(double R, double P, double turns, double lead) {
  const double c = P / (2.0 * std::numbers::pi);
  const Eigen::Vector3d start(R, 0.0, 0.0), tangent = Eigen::Vector3d(0.0, R, c).normalized();
  std::vector<Eigen::Vector3d> p = straight_points(start - lead * tangent, start);
  const int n = static_cast<int>(turns * 2.0 * std::numbers::pi * std::sqrt(R * R + c * c) / 0.5);
  for (int i = 1; i <= n; ++i) {
    const double t = turns * 2.0 * std::numbers::pi * i / n;
    p.emplace_back(R * std::cos(t), R * std::sin(t), c * t);
  }
  const int last = static_cast<int>(p.size()) - 1;
  return make_trajectory(std::move(p), last, "helix");
}

Trajectory s_curve_trajectory(double R, double lead) {
  std::vector<Eigen::Vector3d> p = straight_points({0, 0, 0}, {0, 0, lead});
  const int n = static_cast<int>(R * std::numbers::pi / 2.0 / 0.5);
  for (int i = 1; i <= n; ++i) {
    const double a = std::numbers::pi / 2.0 * i / n;
    p.emplace_back(R - R * std::cos(a), 0.0, lead + R * std::sin(a));
  }
  const Eigen::Vector3d o(R, 0.0, lead + R);
  for (int i = 1; i <= n; ++i) {
    const double a = std::numbers::pi / 2.0 * i / n;
    p.push_back(o + Eigen::Vector3d(R * std::sin(a), R - R * std::cos(a), 0.0));
  }
  const Eigen::Vector3d e = o + Eigen::Vector3d(R, R, 0.0);
  const auto tail = straight_points(e, e + Eigen::Vector3d(0.0, lead, 0.0));
  p.insert(p.end(), tail.begin() + 1, tail.end());
  const int last = static_cast<int>(p.size()) - 1;
  return make_trajectory(std::move(p), last, "s-curve");
}

}  // namespace endoproto
