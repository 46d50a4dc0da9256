#include "stages/centreline/centring.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "stages/centreline/polyline_ops.hpp"

namespace endoproto {

namespace {

double min_spacing(const ImageGeometry& g) { return g.spacing_mm.minCoeff(); }

}  // namespace

bool inside_grid_box(const ImageGeometry& g, const Eigen::Vector3d& p, double tol_voxels) {
  const Eigen::Vector3d u = g.index_from_world(p);
  for (int a = 0; a < 3; ++a)
    if (u[a] < -tol_voxels || u[a] > double(g.size[a] - 1) + tol_voxels) return false;
  return true;
}

double exit_distance_from_box(const ImageGeometry& g, const Eigen::Vector3d& p, const Eigen::Vector3d& dir) {
  if (!inside_grid_box(g, p, 1e-6)) return -1.0;
  const Eigen::Vector3d u = g.index_from_world(p);
  // Direction in index units per mm.
  const Eigen::Vector3d du = (g.direction.transpose() * dir).cwiseQuotient(g.spacing_mm);
  double s = INFINITY;
  for (int a = 0; a < 3; ++a) {
    if (du[a] > 1e-12) s = std::min(s, (double(g.size[a] - 1) - u[a]) / du[a]);
    else if (du[a] < -1e-12) s = std::min(s, -u[a] / du[a]);
  }
  return std::isfinite(s) ? std::max(0.0, s) : -1.0;
}

namespace {

// The trilinear distance along one ray p + s dir, in index space: u(s) = u0 + s du. Inside the
// box of voxel centres the value is read directly (eight voxels, no gradient, no call);
// elsewhere DistanceGrid::sample's own clamping applies. Equals grid.distance(p + s dir,
// Trilinear) up to the rounding of u.
class RaySampler {
 public:
  RaySampler(const DistanceGrid& grid, const Eigen::Vector3d& p, const Eigen::Vector3d& dir)
      : grid_(grid), p_(p), dir_(dir), data_(grid.distance_mm.data()) {
    const ImageGeometry& g = grid.geometry;
    u0_ = (g.direction.transpose() * (p - g.origin_mm)).cwiseQuotient(g.spacing_mm);
    du_ = (g.direction.transpose() * dir).cwiseQuotient(g.spacing_mm);
    for (int a = 0; a < 3; ++a) {
      n_[a] = g.size[a];
      hi_[a] = double(g.size[a] - 1);
    }
    sx_ = g.size[0];
    sxy_ = g.size[0] * g.size[1];
    fast_ = n_[0] > 1 && n_[1] > 1 && n_[2] > 1;
  }
  double operator()(double s) const {
    const double u[3] = {u0_[0] + s * du_[0], u0_[1] + s * du_[1], u0_[2] + s * du_[2]};
    if (!fast_ || !(u[0] >= 0.0 && u[0] <= hi_[0] && u[1] >= 0.0 && u[1] <= hi_[1] && u[2] >= 0.0 && u[2] <= hi_[2]))
      return grid_.distance(p_ + s * dir_, GridInterpolation::Trilinear);
    std::int64_t i0[3];
    double t[3];
    for (int a = 0; a < 3; ++a) {
      i0[a] = static_cast<std::int64_t>(u[a]);
      if (i0[a] > n_[a] - 2) i0[a] = n_[a] - 2;
      t[a] = u[a] - static_cast<double>(i0[a]);
    }
    const float* c = data_ + i0[0] + sx_ * i0[1] + sxy_ * i0[2];
    const double v000 = c[0], v100 = c[1], v010 = c[sx_], v110 = c[sx_ + 1];
    const double v001 = c[sxy_], v101 = c[sxy_ + 1], v011 = c[sxy_ + sx_], v111 = c[sxy_ + sx_ + 1];
    const double e00 = v000 + t[0] * (v100 - v000), e10 = v010 + t[0] * (v110 - v010);
    const double e01 = v001 + t[0] * (v101 - v001), e11 = v011 + t[0] * (v111 - v011);
    const double f0 = e00 + t[1] * (e10 - e00), f1 = e01 + t[1] * (e11 - e01);
    return f0 + t[2] * (f1 - f0);
  }

 private:
  const DistanceGrid& grid_;
  Eigen::Vector3d p_, dir_, u0_, du_;
  const float* data_;
  std::int64_t n_[3], sx_, sxy_;
  double hi_[3];
  bool fast_;
};

}  // namespace

WallHit cast_to_wall(const DistanceGrid& grid, const Eigen::Vector3d& p, const Eigen::Vector3d& dir,
                     double max_mm) {
  WallHit hit;
  const double h = min_spacing(grid.geometry);
  const RaySampler phi_lin(grid, p, dir);
  double s0 = 0.0, f0 = phi_lin(0.0);
  if (!(f0 < 0.0)) {
    hit.found = true;
    return hit;
  }
  // Sphere tracing on the trilinear field (cheap): |phi| is a safe step for a distance field;
  // 0.9 of it and a floor of 0.3 voxel keep the march finite near the wall.
  double s1 = s0, f1 = f0;
  for (;;) {
    s1 = s0 + std::max(0.9 * -f0, 0.3 * h);
    if (s1 > max_mm) {
      s1 = max_mm;
      f1 = phi_lin(s1);
      if (f1 < 0.0) return hit;  // no wall within reach
      break;
    }
    f1 = phi_lin(s1);
    if (f1 >= 0.0) break;
    s0 = s1;
    f0 = f1;
  }
  // Root of the trilinear field in [s0, s1] by the Illinois variant of regula falsi.
  double a = s0, fa = f0, b = s1, fb = f1;
  int side = 0;
  for (int it = 0; it < 30 && b - a > 1e-2 * h; ++it) {
    const double c = (a * fb - b * fa) / (fb - fa);
    const double fc = phi_lin(c);
    if (fc < 0.0) {
      a = c;
      fa = fc;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = c;
      fb = fc;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
  }
  double s = (fb - fa) != 0.0 ? (a * fb - b * fa) / (fb - fa) : 0.5 * (a + b);
  // One Newton step on the C1 interpolant: its zero is closer to a smooth wall than the trilinear
  // one (whose error e grows as h^2 / (8 R) on a tube of radius R), and from there one step leaves
  // an error of order e^2 / R, below 1e-3 voxel (a second step, or a third to confirm, changed
  // radii by less than that and cost a third of the run). Kept within half a voxel and ahead of
  // the origin: where the two interpolants disagree by more than the distance to the wall (noise,
  // a tube a voxel thin) the step would land behind it, a negative distance.
  {
    const DistanceSample d = grid.sample(p + s * dir, GridInterpolation::CatmullRom);
    const double slope = d.gradient.dot(dir);
    const double next = slope > 1e-3 ? s - d.distance_mm / slope : s;
    if (std::isfinite(next) && std::abs(next - s) <= 0.5 * h && next > 0.0) s = next;
  }
  hit.found = true;
  hit.distance_mm = s;
  // Within a voxel of the box's faces a crossing may be the box itself (data beyond it is
  // extrapolated) or the cap closing a padded grid: neither is the duct's wall.
  hit.at_border = !inside_grid_box(grid.geometry, p + s * dir, -1.0 + 1e-3);
  return hit;
}

CrossSection centre_cross_section(const DistanceGrid& grid, const Eigen::Vector3d& p0,
                                  const Eigen::Vector3d& t, double scale_mm, int rounds) {
  constexpr int kRays = 16;
  CrossSection out;
  const double h = min_spacing(grid.geometry);
  const Eigen::Vector3d u = any_perpendicular(t);
  const Eigen::Vector3d v = t.cross(u).normalized();
  const double scale = std::max(scale_mm, h);
  const double max_ray = 3.0 * scale + 4.0 * h;
  const double max_move = std::max(scale, 2.0 * h);
  Eigen::Vector3d p = p0;
  if (!(grid.distance(p, GridInterpolation::CatmullRom) < 0.0)) return out;
  for (int round = 0; round < std::max(1, rounds); ++round) {
    std::array<double, kRays> angle{};
    std::array<Eigen::Vector2d, kRays> q;
    int n = 0, missed = 0;
    for (int k = 0; k < kRays; ++k) {
      const double th = 2.0 * std::numbers::pi * k / kRays;
      const Eigen::Vector3d dir = std::cos(th) * u + std::sin(th) * v;
      const WallHit hit = cast_to_wall(grid, p, dir, max_ray);
      missed += !hit.found;
      if (!hit.found || hit.at_border || hit.distance_mm <= 0.0) continue;
      angle[n] = th;
      q[n] = Eigen::Vector2d(std::cos(th), std::sin(th)) * hit.distance_mm;
      ++n;
    }
    // Every point's 2D coordinates are relative to p in the (u, v) basis.
    auto fit = [&](const bool* use, Eigen::Vector2d& c, double& r) {
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      int m = 0;
      for (int i = 0; i < n; ++i) {
        if (!use[i]) continue;
        const Eigen::Vector3d row(q[i].x(), q[i].y(), 1.0);
        const double rhs = -q[i].squaredNorm();
        A += row * row.transpose();
        b += row * rhs;
        ++m;
      }
      if (m < 6) return false;
      const Eigen::Vector3d x = A.ldlt().solve(b);
      if (!x.allFinite()) return false;
      c = Eigen::Vector2d(-0.5 * x[0], -0.5 * x[1]);
      const double r2 = c.squaredNorm() - x[2];
      if (!(r2 > 0.0)) return false;
      r = std::sqrt(r2);
      return true;
    };
    if (n < 6) return out;
    bool use[kRays];
    for (int i = 0; i < n; ++i) use[i] = true;
    Eigen::Vector2d c;
    double r;
    if (!fit(use, c, r)) return out;
    // Robust refits: a ray escaping down a side branch or into a neighbouring tube at a junction
    // lands off the circle of the others. Hits farther from the circle than three robust standard
    // deviations of the residuals (and 0.05 voxel, the interpolation's own error) are dropped.
    int kept = n;
    for (int iter = 0; iter < 3; ++iter) {
      double res[kRays], sorted[kRays];
      for (int i = 0; i < n; ++i) sorted[i] = res[i] = std::abs((q[i] - c).norm() - r);
      std::nth_element(sorted, sorted + n / 2, sorted + n);
      const double limit = std::max(3.0 * 1.4826 * sorted[n / 2], 0.05 * h);
      int now = 0;
      bool changed = false;
      for (int i = 0; i < n; ++i) {
        const bool keep = res[i] <= limit;
        changed = changed || keep != use[i];
        use[i] = keep;
        now += keep;
      }
      kept = now;
      if (!changed) break;
      if (!fit(use, c, r)) return out;
    }
    // The kept hits must surround the point: no angular gap larger than half a turn plus one ray
    // (an opening's border cuts the section in half).
    double prev = -1.0, first = -1.0, gap = 0.0;
    for (int i = 0; i < n; ++i) {
      if (!use[i]) continue;
      if (prev >= 0.0) gap = std::max(gap, angle[i] - prev);
      else first = angle[i];
      prev = angle[i];
    }
    gap = std::max(gap, first + 2.0 * std::numbers::pi - prev);
    if (gap > std::numbers::pi * (1.0 + 2.0 / kRays) + 1e-9) return out;
    const Eigen::Vector3d next = p + c.x() * u + c.y() * v;
    if ((next - p0).norm() > max_move) return out;
    if (!(grid.distance(next, GridInterpolation::CatmullRom) < 0.0)) return out;
    const double moved = (next - p).norm();
    p = next;
    out.radius_mm = r;
    out.hits = kept;
    out.valid = n;
    out.missed = missed;
    if (moved < 1e-3 * h) break;
  }
  out.ok = true;
  out.centre = p;
  out.moved_mm = (p - p0).norm();
  return out;
}

double section_aspect(const DistanceGrid& grid, const Eigen::Vector3d& p, const Eigen::Vector3d& t, double scale_mm) {
  constexpr int kRays = 16;
  const double h = min_spacing(grid.geometry);
  const Eigen::Vector3d u = any_perpendicular(t);
  const Eigen::Vector3d v = t.cross(u).normalized();
  const double max_ray = 3.0 * std::max(scale_mm, h) + 4.0 * h;
  Eigen::Vector2d q[kRays];
  int n = 0;
  for (int k = 0; k < kRays; ++k) {
    const double th = 2.0 * std::numbers::pi * k / kRays;
    const WallHit hit = cast_to_wall(grid, p, std::cos(th) * u + std::sin(th) * v, max_ray);
    if (hit.found && !hit.at_border && hit.distance_mm > 0.0) q[n++] = Eigen::Vector2d(std::cos(th), std::sin(th)) * hit.distance_mm;
  }
  if (n < 6) return 0.0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i) mean += q[i];
  mean /= n;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int i = 0; i < n; ++i) cov += (q[i] - mean) * (q[i] - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  const double lo = eig.eigenvalues()[0], hi = eig.eigenvalues()[1];
  return lo > 0.0 ? std::sqrt(hi / lo) : 0.0;
}

double inscribed_radius(const DistanceGrid& grid, const Eigen::Vector3d& c0, const Eigen::Vector3d& t,
                        double scale_mm, int ignore_side) {
  const double h = min_spacing(grid.geometry);
  double depth = -grid.distance(c0, GridInterpolation::CatmullRom);
  // A point on a crop plane is measured half a voxel in from it.
  Eigen::Vector3d c = c0;
  if (ignore_side != 0 && depth < 0.25 * h) {
    c = c0 - ignore_side * 0.5 * h * t;
    depth = -grid.distance(c, GridInterpolation::CatmullRom);
  }
  if (!(depth > 0.0)) return 0.0;
  const Eigen::Vector3d u = any_perpendicular(t);
  const Eigen::Vector3d v = t.cross(u).normalized();
  const double max_ray = 3.0 * std::max(scale_mm, depth) + 4.0 * h;
  auto probe = [&](const Eigen::Vector3d& dir) -> double {
    if (ignore_side != 0 && dir.dot(t) * ignore_side > 1e-9) return INFINITY;
    const WallHit hit = cast_to_wall(grid, c, dir, max_ray);
    return hit.found && !hit.at_border ? hit.distance_mm : INFINITY;
  };
  // The sphere touches the wall where the wall distance over directions is smallest; that place
  // may lie anywhere about c (ahead of it at a bifurcation's carina, off the normal plane on the
  // inside of a bend), so the directions cover the whole sphere: a Fibonacci lattice (about 35
  // degrees apart) finds the basins, and a pattern search on the sphere descends from the best
  // lattice direction to its minimum (to about 0.1 degree), then from the best one of another
  // basin when that could still be lower. Any direction gives a wall distance >= the sphere's
  // radius, so the search only ever lowers it towards the true value.
  constexpr int kLattice = 32;
  std::array<double, kLattice> dist;
  std::array<Eigen::Vector3d, kLattice> dirs;
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < kLattice; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / kLattice, rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * k;
    dirs[k] = (rho * std::cos(phi)) * u + (rho * std::sin(phi)) * v + z * t;
    dist[k] = probe(dirs[k]);
  }
  auto descend = [&](int start, Eigen::Vector3d& d) {
    d = dirs[start];
    double here = dist[start];
    double step = 0.3;  // radians
    for (int it = 0; it < 48 && step > 2e-3; ++it) {
      const Eigen::Vector3d e1 = any_perpendicular(d).normalized(), e2 = d.cross(e1).normalized();
      const Eigen::Vector3d trial[4] = {d + step * e1, d - step * e1, d + step * e2, d - step * e2};
      int move = -1;
      double lowest = here;
      for (int q = 0; q < 4; ++q) {
        const double s = probe(trial[q].normalized());
        if (s < lowest) {
          lowest = s;
          move = q;
        }
      }
      if (move < 0) {
        step *= 0.5;
        continue;
      }
      d = trial[move].normalized();
      here = lowest;
    }
    return here;
  };
  int first = -1, second = -1;
  for (int k = 0; k < kLattice; ++k)
    if (std::isfinite(dist[k]) && (first < 0 || dist[k] < dist[first])) first = k;
  Eigen::Vector3d touch = Eigen::Vector3d::Zero();
  double sphere = INFINITY;
  if (first >= 0) {
    sphere = descend(first, touch);
    // Lattice values overestimate their basin's minimum by well under a quarter.
    for (int k = 0; k < kLattice; ++k)
      if (dist[k] < 1.25 * sphere && dirs[k].dot(dirs[first]) < std::cos(60.0 * std::numbers::pi / 180.0) &&
          (second < 0 || dist[k] < dist[second]))
        second = k;
    if (second >= 0) {
      Eigen::Vector3d other;
      const double s2 = descend(second, other);
      if (s2 < sphere) {
        sphere = s2;
        touch = other;
      }
    }
  }
  // The whole sphere's estimate: the wall distance averaged over a patch of about a voxel about
  // the touching point (centre and four rays around it), against wall noise and the facets of a
  // devoxelised surface (whose faces lie inside its vertices by h^2 / 8R).
  if (std::isfinite(sphere)) {
    const double alpha = std::clamp(h / sphere, 5.0 * std::numbers::pi / 180.0, 36.0 * std::numbers::pi / 180.0);
    const Eigen::Vector3d e1 = any_perpendicular(touch).normalized(), e2 = touch.cross(e1).normalized();
    double sum = sphere;
    int m = 1;
    for (const Eigen::Vector3d& e : {e1, Eigen::Vector3d(-e1), e2, Eigen::Vector3d(-e2)}) {
      const double x = probe((std::cos(alpha) * touch + std::sin(alpha) * e).normalized());
      if (std::isfinite(x)) {
        sum += x;
        ++m;
      }
    }
    sphere = sum / m;
  }
  // The cross-section's estimate: per ring of rays in the normal plane of t and in cones at 30
  // and 60 degrees about it, the smallest wall distance after a circular moving average over
  // neighbouring rays (five on the 20-ray ring, three on the others), and along +-t. On a tube
  // it is exact (its rays all meet the wall at R) where the patch above is inflated by the wall's
  // tilt along the axis; it misses a touching point ahead (a carina) or off its cones, which the
  // whole sphere finds. The radius is the smaller of the two.
  double ring_best = INFINITY;
  struct Ring { double elevation_deg; int rays; int half_window; };
  constexpr Ring rings[] = {{0.0, 20, 2}, {30.0, 10, 1}, {-30.0, 10, 1}, {60.0, 6, 1}, {-60.0, 6, 1}};
  for (const Ring& ring : rings) {
    const double el = ring.elevation_deg * std::numbers::pi / 180.0;
    double d[24];
    for (int k = 0; k < ring.rays; ++k) {
      const double th = 2.0 * std::numbers::pi * (k + 0.5 * (ring.elevation_deg != 0.0)) / ring.rays;
      d[k] = probe(std::cos(el) * (std::cos(th) * u + std::sin(th) * v) + std::sin(el) * t);
    }
    for (int k = 0; k < ring.rays; ++k) {
      if (!std::isfinite(d[k])) continue;
      double sum = 0.0;
      int m = 0;
      for (int w = -ring.half_window; w <= ring.half_window; ++w) {
        const double x = d[(k + w + ring.rays) % ring.rays];
        if (std::isfinite(x)) {
          sum += x;
          ++m;
        }
      }
      ring_best = std::min(ring_best, sum / m);
    }
  }
  for (const double sign : {1.0, -1.0}) ring_best = std::min(ring_best, probe(sign * t));
  const double best = std::min(sphere, ring_best);
  if (!std::isfinite(best)) return ignore_side != 0 ? 0.0 : depth;
  return best > 0.0 ? best : depth;
}

}  // namespace endoproto
