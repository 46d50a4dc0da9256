// Analytic phantoms and independent geometric checks for the devoxelise tests.
// Phantoms are built in memory: a shape's exact signed distance d (mm, negative inside) is
// either the voxel value itself (a level set, --inside below at iso 0) or turned into an MRI-
// like intensity with a partial-volume edge, I = bg + (fg - bg) erfc(d / (sqrt(2) sigma)) / 2,
// whose half-way iso-surface (fg + bg) / 2 is exactly d = 0.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "formats/mesh.hpp"
#include "formats/volume.hpp"

namespace devox_test {

using endoproto::ImageGeometry;
using endoproto::SurfaceMesh;
using endoproto::Volume;
using Eigen::Vector3d;

using Sdf = std::function<double(const Vector3d&)>;

inline double sphere_sdf(const Vector3d& p, const Vector3d& c, double r) { return (p - c).norm() - r; }

// Infinite straight tube of radius r around the line through c with unit direction a.
inline double tube_sdf(const Vector3d& p, const Vector3d& c, const Vector3d& a, double r) {
  const Vector3d q = p - c;
  return (q - q.dot(a) * a).norm() - r;
}

// Torus of major radius R (in the plane through c normal to unit n) and minor radius r: an arc
// of it is a curved tube of constant radius.
inline double torus_sdf(const Vector3d& p, const Vector3d& c, const Vector3d& n, double R, double r) {
  const Vector3d q = p - c;
  const double h = q.dot(n);
  const double rho = (q - h * n).norm();
  return std::hypot(rho - R, h) - r;
}

// Exact signed distance to the axis-aligned ellipsoid with semi-axes e (any order) centred at c:
// the closest point solves a one-dimensional root problem (Eberly, "Distance from a point to an
// ellipse, an ellipsoid, or a hyperellipsoid", 2013), solved by bisection to double precision.
inline double ellipsoid_sdf(const Vector3d& p, const Vector3d& c, const Vector3d& e) {
  Vector3d y = (p - c).cwiseAbs();
  // Degenerate axes (y_i = 0) are handled by the general formula with the root in t >= -e_min^2.
  const double inside_test = (y.array() / e.array()).square().sum();
  auto F = [&](double t) {
    double s = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double v = e[i] * y[i] / (t + e[i] * e[i]);
      s += v * v;
    }
    return s - 1.0;
  };
  const double emin2 = e.minCoeff() * e.minCoeff();
  double lo = -emin2, hi = (y.norm() + e.maxCoeff()) * e.maxCoeff();
  // F decreases on (-emin^2, inf); when no root exists in it (point on a degenerate axis deep
  // inside), the closest point is found on the principal section, approximated by t -> -emin^2.
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (F(mid) > 0.0 ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  Vector3d x;
  for (int i = 0; i < 3; ++i) x[i] = e[i] * e[i] * y[i] / (t + e[i] * e[i]);
  const double d = (x - y).norm();
  return inside_test < 1.0 ? -d : d;
}

inline ImageGeometry make_geometry(std::int64_t nx, std::int64_t ny, std::int64_t nz, const Vector3d& spacing,
                                   const Vector3d& origin = Vector3d::Zero(),
                                   const Eigen::Matrix3d& direction = Eigen::Matrix3d::Identity()) {
  ImageGeometry g;
  g.size = {nx, ny, nz};
  g.spacing_mm = spacing;
  g.origin_mm = origin;
  g.direction = direction;
  return g;
}

// The volume's voxels: the signed distance itself (level set) or the erfc intensity.
struct Intensity {
  bool level_set = false;
  double bg = 100.0, fg = 1000.0, sigma_pv_mm = 0.25;
  double noise_sigma = 0.0;
  std::uint64_t seed = 1;
  double iso() const { return level_set ? 0.0 : 0.5 * (bg + fg); }
};

inline Volume make_phantom(const ImageGeometry& g, const Sdf& sdf, const Intensity& in) {
  Volume v = endoproto::make_volume(g, endoproto::PixelType::Float32);
  auto& out = v.as<float>();
  std::mt19937_64 rng(in.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const Vector3d p = g.world_from_index(Vector3d(double(i), double(j), double(k)));
        const double d = sdf(p);
        double value = in.level_set ? d : in.bg + (in.fg - in.bg) * 0.5 * std::erfc(d / (std::sqrt(2.0) * in.sigma_pv_mm));
        if (in.noise_sigma > 0.0) value += in.noise_sigma * noise(rng);
        out[static_cast<size_t>(g.linear_index(i, j, k))] = static_cast<float>(value);
      }
  return v;
}

// Generalised winding number of a closed oriented mesh about p (solid angles, Van Oosterom &
// Strackee 1983): 1 inside, 0 outside, independent of the code under test.
inline double winding_number(const SurfaceMesh& m, const Vector3d& p) {
  double total = 0.0;
  for (const auto& f : m.faces) {
    const Vector3d a = m.vertices[static_cast<size_t>(f[0])] - p;
    const Vector3d b = m.vertices[static_cast<size_t>(f[1])] - p;
    const Vector3d c = m.vertices[static_cast<size_t>(f[2])] - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2.0 * std::atan2(num, den);
  }
  return total / (4.0 * M_PI);
}

// Brute-force closest distance from p to the triangle (a, b, c), by projection and edge checks.
inline double point_triangle_distance(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d n = (b - a).cross(c - a);
  const double nn = n.squaredNorm();
  if (nn > 0.0) {
    const Vector3d q = p - n * (n.dot(p - a) / nn);
    const double u = (b - q).cross(c - q).dot(n), v = (c - q).cross(a - q).dot(n), w = (a - q).cross(b - q).dot(n);
    if (u >= 0.0 && v >= 0.0 && w >= 0.0) return (p - q).norm();
  }
  auto seg = [&](const Vector3d& s, const Vector3d& t) {
    const Vector3d d = t - s;
    const double len2 = d.squaredNorm();
    const double x = len2 > 0.0 ? std::clamp((p - s).dot(d) / len2, 0.0, 1.0) : 0.0;
    return (p - (s + x * d)).norm();
  };
  return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

inline double brute_mesh_distance(const SurfaceMesh& m, const Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& f : m.faces)
    best = std::min(best, point_triangle_distance(p, m.vertices[static_cast<size_t>(f[0])],
                                                  m.vertices[static_cast<size_t>(f[1])],
                                                  m.vertices[static_cast<size_t>(f[2])]));
  return best;
}

// Vertices of wall faces (label 0): those are on grid edges between real voxels.
inline std::vector<Vector3d> wall_vertices(const SurfaceMesh& m) {
  std::vector<std::uint8_t> wall(m.vertices.size(), 0);
  for (size_t f = 0; f < m.faces.size(); ++f)
    if (m.face_labels.empty() || m.face_labels[f] == 0)
      for (int c = 0; c < 3; ++c) wall[static_cast<size_t>(m.faces[f][c])] = 1;
  std::vector<Vector3d> out;
  for (size_t v = 0; v < m.vertices.size(); ++v)
    if (wall[v]) out.push_back(m.vertices[v]);
  return out;
}

struct ErrorStats {
  double rms = 0.0, max = 0.0, mean = 0.0;
  std::int64_t n = 0;
};

inline ErrorStats error_stats(const std::vector<double>& e) {
  ErrorStats s;
  s.n = static_cast<std::int64_t>(e.size());
  for (double x : e) {
    s.rms += x * x;
    s.mean += std::abs(x);
    s.max = std::max(s.max, std::abs(x));
  }
  if (s.n) {
    s.rms = std::sqrt(s.rms / s.n);
    s.mean /= s.n;
  }
  return s;
}

}  // namespace devox_test
