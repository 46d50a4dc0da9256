#include "stages/report/slice_plane.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>

namespace endoproto::report {

const char* plane_name(PlaneKind k) {
  switch (k) {
    case PlaneKind::Axial: return "axial";
    case PlaneKind::Coronal: return "coronal";
    case PlaneKind::Sagittal: return "sagittal";
  }
  return "axial";
}

SlicePlane make_slice_plane(const ImageGeometry& geometry, PlaneKind kind, const Eigen::Vector3d& point_mm,
                            int long_side_px) {
  SlicePlane s;
  s.kind = kind;
  switch (kind) {
    case PlaneKind::Axial: s.right = Eigen::Vector3d::UnitX(); s.down = Eigen::Vector3d::UnitY(); break;
    case PlaneKind::Coronal: s.right = Eigen::Vector3d::UnitX(); s.down = -Eigen::Vector3d::UnitZ(); break;
    case PlaneKind::Sagittal: s.right = Eigen::Vector3d::UnitY(); s.down = -Eigen::Vector3d::UnitZ(); break;
  }
  s.normal = s.right.cross(s.down);
  Eigen::Vector3d lo, hi;
  geometry.world_bounds(lo, hi);
  // Extent along right and down: the box corners' projections.
  double u0 = INFINITY, u1 = -INFINITY, v0 = INFINITY, v1 = -INFINITY;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d p((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z());
    u0 = std::min(u0, p.dot(s.right));
    u1 = std::max(u1, p.dot(s.right));
    v0 = std::min(v0, p.dot(s.down));
    v1 = std::max(v1, p.dot(s.down));
  }
  const int n = std::max(2, long_side_px);
  const double extent = std::max(u1 - u0, v1 - v0);
  s.pixel_mm = extent > 0 ? extent / (n - 1) : geometry.spacing_mm.minCoeff();
  s.width = std::max(1, static_cast<int>(std::floor((u1 - u0) / s.pixel_mm + 1e-9)) + 1);
  s.height = std::max(1, static_cast<int>(std::floor((v1 - v0) / s.pixel_mm + 1e-9)) + 1);
  const double w = point_mm.dot(s.normal);
  s.origin_mm = u0 * s.right + v0 * s.down + w * s.normal;
  return s;
}

std::vector<float> sample_slice(const Volume& volume, const SlicePlane& plane) {
  const ImageGeometry& g = volume.geometry;
  const Eigen::Matrix3d index_from_world = g.world_from_index_linear().inverse();
  const Eigen::Vector3d base = index_from_world * (plane.origin_mm - g.origin_mm);
  const Eigen::Vector3d dc = index_from_world * (plane.pixel_mm * plane.right);
  const Eigen::Vector3d dr = index_from_world * (plane.pixel_mm * plane.down);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> out(static_cast<std::size_t>(plane.width) * plane.height, nan);
  constexpr double kSlack = 1e-6;
  for (int r = 0; r < plane.height; ++r) {
    for (int c = 0; c < plane.width; ++c) {
      const Eigen::Vector3d ijk = base + c * dc + r * dr;
      std::int64_t i0[3];
      double f[3];
      bool inside = true;
      for (int a = 0; a < 3; ++a) {
        const double n1 = static_cast<double>(g.size[a] - 1);
        if (ijk[a] < -kSlack || ijk[a] > n1 + kSlack) { inside = false; break; }
        const double x = std::clamp(ijk[a], 0.0, n1);
        i0[a] = std::min(static_cast<std::int64_t>(std::floor(x)), std::max<std::int64_t>(0, g.size[a] - 2));
        f[a] = g.size[a] > 1 ? x - static_cast<double>(i0[a]) : 0.0;
      }
      if (!inside) continue;
      double v = 0.0;
      for (int corner = 0; corner < 8; ++corner) {
        double w = 1.0;
        std::int64_t idx[3];
        for (int a = 0; a < 3; ++a) {
          const int bit = (corner >> a) & 1;
          w *= bit ? f[a] : 1.0 - f[a];
          idx[a] = std::min(i0[a] + bit, g.size[a] - 1);
        }
        if (w != 0.0) v += w * volume.value(idx[0], idx[1], idx[2]);
      }
      out[static_cast<std::size_t>(r) * plane.width + c] = static_cast<float>(v);
    }
  }
  return out;
}

}  // namespace endoproto::report
