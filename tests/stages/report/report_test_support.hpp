// Small fixtures of the report tests: volumes with a known field, straight centrelines.
#pragma once

#include <Eigen/Core>
#include <functional>

#include "formats/centreline.hpp"
#include "formats/volume.hpp"

namespace endoproto::testing {

// A float32 volume whose voxel (i, j, k) holds f(world position of its centre).
inline Volume field_volume(const ImageGeometry& g, const std::function<double(const Eigen::Vector3d&)>& f) {
  Volume v = make_volume(g, PixelType::Float32);
  auto& a = v.as<float>();
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        a[g.linear_index(i, j, k)] =
            static_cast<float>(f(g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)))));
  return v;
}

// One branch from `from` to `to` sampled every `step` mm, constant radius.
inline Centreline straight_centreline(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double radius_mm,
                                      double step_mm = 0.5) {
  Centreline c;
  CentrelineBranch b;
  const int n = static_cast<int>((to - from).norm() / step_mm) + 1;
  for (int s = 0; s <= n; ++s) {
    CentrelinePoint p;
    p.position_mm = from + (to - from) * (double(s) / n);
    p.radius_mm = radius_mm;
    b.points.push_back(p);
  }
  c.branches.push_back(b);
  build_nodes(c);
  return c;
}

}  // namespace endoproto::testing
