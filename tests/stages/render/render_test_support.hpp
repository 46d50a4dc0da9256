// Fixtures of the render tests: a closed polygonal tube whose ray intersections are known exactly.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "formats/mesh.hpp"

namespace endoproto::render::testing {

// A closed tube along +z (LPS mm): a regular `sides`-gon prism of circumradius `radius`, z in
// [0, length] (shifted by `offset`), wall split into `rings` - 1 bands, both ends closed by fans
// around a centre vertex. Wound counter-clockwise seen from outside (outward normals).
struct Tube {
  double radius = 5.0;
  double length = 40.0;
  int sides = 48;
  int rings = 21;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();

  double angle(int i) const { return 2.0 * std::numbers::pi * i / sides; }

  SurfaceMesh mesh() const {
    SurfaceMesh m;
    for (int k = 0; k < rings; ++k)
      for (int i = 0; i < sides; ++i)
        m.vertices.push_back(offset + Eigen::Vector3d(radius * std::cos(angle(i)), radius * std::sin(angle(i)),
                                                      length * k / (rings - 1)));
    auto v = [&](int k, int i) { return static_cast<std::int32_t>(k * sides + (i % sides)); };
    for (int k = 0; k + 1 < rings; ++k)
      for (int i = 0; i < sides; ++i) {
        m.faces.push_back({v(k, i), v(k, i + 1), v(k + 1, i + 1)});
        m.faces.push_back({v(k, i), v(k + 1, i + 1), v(k + 1, i)});
      }
    const auto bottom = static_cast<std::int32_t>(m.vertices.size());
    m.vertices.push_back(offset);
    const auto top = static_cast<std::int32_t>(m.vertices.size());
    m.vertices.push_back(offset + Eigen::Vector3d(0, 0, length));
    for (int i = 0; i < sides; ++i) {
      m.faces.push_back({bottom, v(0, i + 1), v(0, i)});
      m.faces.push_back({top, v(rings - 1, i), v(rings - 1, i + 1)});
    }
    return m;
  }

  // Exact distance from an inside point along a unit direction to the prism's boundary: the
  // nearest of the side and cap planes the ray moves towards (the prism is convex).
  double exit_distance(const Eigen::Vector3d& p_world, const Eigen::Vector3d& d) const {
    const Eigen::Vector3d p = p_world - offset;
    double best = std::numeric_limits<double>::infinity();
    const double apothem = radius * std::cos(std::numbers::pi / sides);
    for (int i = 0; i < sides; ++i) {
      const double mid = angle(i) + std::numbers::pi / sides;
      const Eigen::Vector3d n(std::cos(mid), std::sin(mid), 0.0);
      const double dn = d.dot(n);
      if (dn > 0) best = std::min(best, (apothem - p.dot(n)) / dn);
    }
    if (d.z() > 0) best = std::min(best, (length - p.z()) / d.z());
    if (d.z() < 0) best = std::min(best, -p.z() / d.z());
    return best;
  }
};

}  // namespace endoproto::render::testing
