// Analytic ducts for the centreline tests: tubes swept along known curves, sampled into signed
// distance grids as min over tubes of |x - c(t*)| - r(t*) (t* the closest point of a dense
// polyline of the curve, 0.05 mm steps: its chord error is below 1e-4 mm on these curves), with
// the exact truth centreline clipped to the grid's box of voxel centres.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>
#include <random>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/distance_grid.hpp"

namespace endoproto::testing {

struct Tube {
  std::vector<Eigen::Vector3d> points;  // dense polyline, LPS mm
  std::vector<double> radius_mm;        // per point
};

// Samples curve(t), t in [t0, t1], every ~step_mm of arc.
inline Tube make_tube(const std::function<Eigen::Vector3d(double)>& curve,
                      const std::function<double(double)>& radius, double t0, double t1,
                      double step_mm = 0.05) {
  double length = 0.0;
  Eigen::Vector3d prev = curve(t0);
  for (int i = 1; i <= 20000; ++i) {
    const Eigen::Vector3d p = curve(t0 + (t1 - t0) * i / 20000.0);
    length += (p - prev).norm();
    prev = p;
  }
  const int n = std::max(2, static_cast<int>(std::ceil(length / step_mm)));
  Tube tube;
  for (int i = 0; i <= n; ++i) {
    const double t = t0 + (t1 - t0) * i / double(n);
    tube.points.push_back(curve(t));
    tube.radius_mm.push_back(radius(t));
  }
  return tube;
}

struct GridSpec {
  std::array<std::int64_t, 3> size{64, 64, 64};
  Eigen::Vector3d spacing_mm{0.5, 0.5, 0.5};
  Eigen::Vector3d centre_mm{0.0, 0.0, 0.0};  // LPS position of the box's centre
  Eigen::Matrix3d direction = Eigen::Matrix3d::Identity();
};

inline ImageGeometry make_geometry(const GridSpec& s) {
  ImageGeometry g;
  g.size = s.size;
  g.spacing_mm = s.spacing_mm;
  g.direction = s.direction;
  const Eigen::Vector3d half((s.size[0] - 1) * 0.5, (s.size[1] - 1) * 0.5, (s.size[2] - 1) * 0.5);
  g.origin_mm = s.centre_mm - g.direction * s.spacing_mm.asDiagonal() * half;
  return g;
}

// Signed distance grid of the union of the tubes: exact within `band_mm` of each tube's surface,
// +band_mm beyond (where the centreline stage never looks). Each segment of each tube's polyline
// is splatted over the voxels of its bounding box grown by its radius plus the band.
inline DistanceGrid make_grid(const GridSpec& spec, const std::vector<Tube>& tubes, double band_mm = 2.0) {
  DistanceGrid grid;
  grid.geometry = make_geometry(spec);
  const ImageGeometry& g = grid.geometry;
  grid.distance_mm.assign(static_cast<std::size_t>(g.voxel_count()), static_cast<float>(band_mm));
  std::vector<double> best(grid.distance_mm.size(), band_mm);
  for (const Tube& tube : tubes) {
    for (std::size_t s = 0; s + 1 < tube.points.size(); ++s) {
      const Eigen::Vector3d a = tube.points[s], b = tube.points[s + 1];
      const double ra = tube.radius_mm[s], rb = tube.radius_mm[s + 1];
      const double reach = std::max(ra, rb) + band_mm;
      Eigen::Vector3d lo = a.cwiseMin(b).array() - reach, hi = a.cwiseMax(b).array() + reach;
      // Index box of the world box (any direction matrix: take the 8 corners).
      Eigen::Vector3d ulo = Eigen::Vector3d::Constant(INFINITY), uhi = Eigen::Vector3d::Constant(-INFINITY);
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d corner((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z());
        const Eigen::Vector3d u = g.index_from_world(corner);
        ulo = ulo.cwiseMin(u);
        uhi = uhi.cwiseMax(u);
      }
      std::int64_t i0[3], i1[3];
      bool empty = false;
      for (int k = 0; k < 3; ++k) {
        i0[k] = std::max<std::int64_t>(0, static_cast<std::int64_t>(std::floor(ulo[k])));
        i1[k] = std::min<std::int64_t>(g.size[k] - 1, static_cast<std::int64_t>(std::ceil(uhi[k])));
        empty = empty || i0[k] > i1[k];
      }
      if (empty) continue;
      const Eigen::Vector3d ab = b - a;
      const double l2 = ab.squaredNorm();
      for (std::int64_t k = i0[2]; k <= i1[2]; ++k)
        for (std::int64_t j = i0[1]; j <= i1[1]; ++j)
          for (std::int64_t i = i0[0]; i <= i1[0]; ++i) {
            const Eigen::Vector3d x = g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
            const double t = l2 > 0.0 ? std::clamp((x - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
            const double d = (x - (a + t * ab)).norm() - (ra + t * (rb - ra));
            double& cur = best[static_cast<std::size_t>(g.linear_index(i, j, k))];
            if (d < cur) cur = d;
          }
    }
  }
  for (std::size_t m = 0; m < best.size(); ++m) grid.distance_mm[m] = static_cast<float>(best[m]);
  return grid;
}

// A grid sampled from any signed distance function (LPS mm -> mm, negative inside).
inline DistanceGrid make_grid_from(const GridSpec& spec, const std::function<double(const Eigen::Vector3d&)>& sdf) {
  DistanceGrid grid;
  grid.geometry = make_geometry(spec);
  const ImageGeometry& g = grid.geometry;
  grid.distance_mm.resize(static_cast<std::size_t>(g.voxel_count()));
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        grid.distance_mm[static_cast<std::size_t>(g.linear_index(i, j, k))] =
            static_cast<float>(sdf(g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)))));
  return grid;
}

// Exact signed distance to a cylinder of radius r along z, closed by flat ends at z = +-half_length.
inline double capped_cylinder(const Eigen::Vector3d& x, double r, double half_length) {
  const double a = std::hypot(x.x(), x.y()) - r, b = std::abs(x.z()) - half_length;
  if (a < 0.0 && b < 0.0) return std::max(a, b);
  return std::hypot(std::max(a, 0.0), std::max(b, 0.0));
}

// Adds white Gaussian noise (sigma_mm per voxel) and a smooth ripple of amplitude ripple_mm to
// the field: a wall that is no longer exactly round nor exactly sampled. Deterministic per seed.
inline void perturb(DistanceGrid& grid, double sigma_mm, double ripple_mm, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&] { return (static_cast<double>(rng() >> 11) + 0.5) * (1.0 / 9007199254740992.0); };
  const ImageGeometry& g = grid.geometry;
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const Eigen::Vector3d x = g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
        const double u1 = uniform(), u2 = uniform();
        const double normal = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
        const double ripple = ripple_mm * std::sin(1.3 * x.x() + 0.4) * std::sin(0.9 * x.y() + 1.1) *
                              std::sin(0.7 * x.z() + 0.3);
        grid.distance_mm[static_cast<std::size_t>(g.linear_index(i, j, k))] += static_cast<float>(sigma_mm * normal + ripple);
      }
}

// The part of a tube's polyline inside the box of voxel centres (the first stretch of it),
// cut exactly at the box faces.
inline Tube clip_to_box(const Tube& tube, const ImageGeometry& g) {
  auto inside = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d u = g.index_from_world(p);
    for (int a = 0; a < 3; ++a)
      if (u[a] < 0.0 || u[a] > double(g.size[a] - 1)) return false;
    return true;
  };
  auto cross = [&](std::size_t out, std::size_t in) {
    double lo = 0.0, hi = 1.0;  // bisection from the outside point towards the inside point
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (inside(tube.points[out] + mid * (tube.points[in] - tube.points[out]))) hi = mid;
      else lo = mid;
    }
    const double r = tube.radius_mm[out] + hi * (tube.radius_mm[in] - tube.radius_mm[out]);
    return std::make_pair(Eigen::Vector3d(tube.points[out] + hi * (tube.points[in] - tube.points[out])), r);
  };
  Tube out;
  std::size_t i = 0;
  while (i < tube.points.size() && !inside(tube.points[i])) ++i;
  if (i == tube.points.size()) return out;
  if (i > 0) {
    const auto [p, r] = cross(i - 1, i);
    out.points.push_back(p);
    out.radius_mm.push_back(r);
  }
  for (; i < tube.points.size() && inside(tube.points[i]); ++i) {
    out.points.push_back(tube.points[i]);
    out.radius_mm.push_back(tube.radius_mm[i]);
  }
  if (i < tube.points.size()) {
    const auto [p, r] = cross(i, i - 1);
    out.points.push_back(p);
    out.radius_mm.push_back(r);
  }
  return out;
}

inline CentrelineBranch to_branch(const Tube& t, int start, int end) {
  CentrelineBranch b;
  b.start_node = start;
  b.end_node = end;
  for (std::size_t i = 0; i < t.points.size(); ++i) {
    CentrelinePoint p;
    p.position_mm = t.points[i];
    p.radius_mm = t.radius_mm[i];
    b.points.push_back(p);
  }
  return b;
}

// Truth of one tube: Source at its first point, End at its last.
inline Centreline truth_single(const Tube& clipped) {
  Centreline c;
  c.nodes.push_back({clipped.points.front(), NodeKind::Source});
  c.nodes.push_back({clipped.points.back(), NodeKind::End});
  c.branches.push_back(to_branch(clipped, 0, 1));
  recompute_arc_and_tangents(c);
  return c;
}

// Truth of a Y: trunk ending at the bifurcation, two branches starting there.
inline Centreline truth_y(const Tube& trunk, const Tube& left, const Tube& right) {
  Centreline c;
  c.nodes.push_back({trunk.points.front(), NodeKind::Source});
  c.nodes.push_back({trunk.points.back(), NodeKind::Bifurcation});
  c.nodes.push_back({left.points.back(), NodeKind::End});
  c.nodes.push_back({right.points.back(), NodeKind::End});
  c.branches.push_back(to_branch(trunk, 0, 1));
  c.branches.push_back(to_branch(left, 1, 2));
  c.branches.push_back(to_branch(right, 1, 3));
  recompute_arc_and_tangents(c);
  return c;
}

// Curves used by several tests (mm).
inline Tube straight_tube(const Eigen::Vector3d& through, const Eigen::Vector3d& dir, double half_length,
                          double r0, double r1) {
  const Eigen::Vector3d d = dir.normalized();
  return make_tube([&](double t) -> Eigen::Vector3d { return through + t * d; },
                   [&](double t) { return r0 + (r1 - r0) * (t + half_length) / (2.0 * half_length); },
                   -half_length, half_length);
}

// An S in the x-z plane: straight lead along +z, an arc of radius rho turning by +angle, the
// opposite arc, a straight lead out; centred at the origin. Tangent-continuous everywhere.
inline Tube s_curve(double rho, double angle, double lead, double r) {
  std::vector<Eigen::Vector3d> pts;
  const double ds = 0.05;
  Eigen::Vector3d p(0.0, 0.0, 0.0);
  double heading = 0.0;  // angle of the tangent from +z towards +x
  auto tangent = [&](double hd) { return Eigen::Vector3d(std::sin(hd), 0.0, std::cos(hd)); };
  pts.push_back(p);
  auto walk = [&](double length, double curvature) {
    const int n = std::max(1, static_cast<int>(std::ceil(length / ds)));
    const double h = length / n;
    for (int i = 0; i < n; ++i) {
      // Exact arc step: chord of an arc of length h.
      if (curvature == 0.0) {
        p += h * tangent(heading);
      } else {
        const double dphi = h * curvature;
        const double chord = 2.0 * std::sin(0.5 * std::abs(dphi)) / std::abs(curvature);
        p += chord * tangent(heading + 0.5 * dphi);
        heading += dphi;
      }
      pts.push_back(p);
    }
  };
  walk(lead, 0.0);
  walk(rho * angle, 1.0 / rho);
  walk(rho * angle, -1.0 / rho);
  walk(lead, 0.0);
  // Centre on the origin.
  const Eigen::Vector3d mid = 0.5 * (pts.front() + pts.back());
  Tube t;
  for (const auto& q : pts) {
    t.points.push_back(q - mid);
    t.radius_mm.push_back(r);
  }
  return t;
}

}  // namespace endoproto::testing
