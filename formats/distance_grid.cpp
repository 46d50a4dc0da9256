#include "formats/distance_grid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "formats/error.hpp"

namespace endoproto {

namespace {

// Per-axis Catmull-Rom weights over real voxel indices start .. start + count - 1. The
// interpolant is separable, so the 3D value is sum w_i w_j w_k phi and each gradient component
// swaps one w for its derivative dw (with respect to the continuous index).
struct AxisWeights {
  std::int64_t start;
  int count;
  double w[4];
  double dw[4];
};

// Clamps the continuous index u onto [0, n-1]. Returns true when u lay outside (the axis then
// contributes no interpolant derivative: moving p along it does not move the clamped point).
inline bool clamp_index(double& u, std::int64_t n) {
  const double hi = static_cast<double>(n - 1);
  if (u < 0.0) { u = 0.0; return true; }
  if (u > hi) { u = hi; return true; }
  return false;
}

// Cell of the clamped index: i0 in [0, n-2] and t in [0, 1]; the last voxel centre belongs to the
// last cell (t = 1) so that u = n-1 needs no special case.
inline void locate(double u, std::int64_t n, std::int64_t& i0, double& t) {
  if (n == 1) { i0 = 0; t = 0.0; return; }
  i0 = static_cast<std::int64_t>(u);  // u >= 0, so truncation is floor
  if (i0 > n - 2) i0 = n - 2;
  t = u - static_cast<double>(i0);
}

// Keys (1981) cubic convolution with a = -0.5 (Catmull-Rom) over taps i0-1 .. i0+2. Taps that
// fall one step outside the grid are ghost samples extrapolated linearly from the two nearest
// real ones (phi[-1] = 2 phi[0] - phi[1], phi[n] = 2 phi[n-1] - phi[n-2]); folding them into the
// weights keeps the interpolant exact for linear fields up to the border, which plain index
// clamping would not.
inline AxisWeights catmull_rom_weights(double u, std::int64_t n) {
  AxisWeights a;
  std::int64_t i0;
  double t;
  locate(u, n, i0, t);
  if (n == 1) {
    a.start = 0;
    a.count = 1;
    a.w[0] = 1.0;
    a.dw[0] = 0.0;
    return a;
  }
  const double t2 = t * t, t3 = t2 * t;
  const double tw[4] = {0.5 * (-t3 + 2.0 * t2 - t), 0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
                        0.5 * (-3.0 * t3 + 4.0 * t2 + t), 0.5 * (t3 - t2)};
  const double tdw[4] = {0.5 * (-3.0 * t2 + 4.0 * t - 1.0), 0.5 * (9.0 * t2 - 10.0 * t),
                         0.5 * (-9.0 * t2 + 8.0 * t + 1.0), 0.5 * (3.0 * t2 - 2.0 * t)};
  if (i0 >= 1 && i0 + 2 <= n - 1) {  // interior: all four taps are real voxels
    a.start = i0 - 1;
    a.count = 4;
    for (int s = 0; s < 4; ++s) {
      a.w[s] = tw[s];
      a.dw[s] = tdw[s];
    }
    return a;
  }
  a.start = i0 > 0 ? i0 - 1 : 0;
  const std::int64_t last = i0 + 2 < n - 1 ? i0 + 2 : n - 1;
  a.count = static_cast<int>(last - a.start + 1);
  for (int s = 0; s < 4; ++s) a.w[s] = a.dw[s] = 0.0;
  auto add = [&a](std::int64_t m, double w, double dw) {
    a.w[m - a.start] += w;
    a.dw[m - a.start] += dw;
  };
  for (int s = 0; s < 4; ++s) {
    const std::int64_t m = i0 - 1 + s;
    if (m < 0) {
      add(0, 2.0 * tw[s], 2.0 * tdw[s]);
      add(1, -tw[s], -tdw[s]);
    } else if (m > n - 1) {
      add(n - 1, 2.0 * tw[s], 2.0 * tdw[s]);
      add(n - 2, -tw[s], -tdw[s]);
    } else {
      add(m, tw[s], tdw[s]);
    }
  }
  return a;
}

// Value and index-space gradient of the trilinear interpolant at the clamped index u.
inline double trilinear(const float* data, const std::array<std::int64_t, 3>& size, const Eigen::Vector3d& u,
                        Eigen::Vector3d& d_index) {
  std::int64_t i0[3], step[3];
  double t[3];
  const std::int64_t stride[3] = {1, size[0], size[0] * size[1]};
  for (int a = 0; a < 3; ++a) {
    locate(u[a], size[a], i0[a], t[a]);
    step[a] = size[a] > 1 ? stride[a] : 0;  // a size-1 axis reads its only voxel twice
  }
  const float* c = data + i0[0] + stride[1] * i0[1] + stride[2] * i0[2];
  const double v000 = c[0], v100 = c[step[0]];
  const double v010 = c[step[1]], v110 = c[step[1] + step[0]];
  const double v001 = c[step[2]], v101 = c[step[2] + step[0]];
  const double v011 = c[step[2] + step[1]], v111 = c[step[2] + step[1] + step[0]];
  // Along i, on the four (j, k) edges of the cell: value and d/di.
  const double e00 = v000 + t[0] * (v100 - v000), g00 = v100 - v000;
  const double e10 = v010 + t[0] * (v110 - v010), g10 = v110 - v010;
  const double e01 = v001 + t[0] * (v101 - v001), g01 = v101 - v001;
  const double e11 = v011 + t[0] * (v111 - v011), g11 = v111 - v011;
  // Along j, on the two k faces.
  const double f0 = e00 + t[1] * (e10 - e00), f1 = e01 + t[1] * (e11 - e01);
  const double h0 = g00 + t[1] * (g10 - g00), h1 = g01 + t[1] * (g11 - g01);
  d_index[0] = h0 + t[2] * (h1 - h0);
  d_index[1] = (1.0 - t[2]) * (e10 - e00) + t[2] * (e11 - e01);
  d_index[2] = f1 - f0;
  return f0 + t[2] * (f1 - f0);
}

// Sum over the tensor-product support. Fixed4: all three axes have the full 4 taps (the interior
// case), whose constant trip counts let the compiler unroll the loops.
template <bool Fixed4>
inline double tensor_sum(const float* data, std::int64_t nx, std::int64_t nxy, const AxisWeights& wi,
                         const AxisWeights& wj, const AxisWeights& wk, Eigen::Vector3d& d_index) {
  const int ci = Fixed4 ? 4 : wi.count, cj = Fixed4 ? 4 : wj.count, ck = Fixed4 ? 4 : wk.count;
  double value = 0.0, di = 0.0, dj = 0.0, dk = 0.0;
  for (int c = 0; c < ck; ++c) {
    const float* slab = data + (wk.start + c) * nxy + (wj.start * nx + wi.start);
    double vk = 0.0, dvk_i = 0.0, dvk_j = 0.0;
    for (int b = 0; b < cj; ++b) {
      const float* row = slab + b * nx;
      double v = 0.0, dv = 0.0;
      for (int a = 0; a < ci; ++a) {
        const double phi = static_cast<double>(row[a]);
        v += wi.w[a] * phi;
        dv += wi.dw[a] * phi;
      }
      vk += wj.w[b] * v;
      dvk_i += wj.w[b] * dv;
      dvk_j += wj.dw[b] * v;
    }
    value += wk.w[c] * vk;
    di += wk.w[c] * dvk_i;
    dj += wk.w[c] * dvk_j;
    dk += wk.dw[c] * vk;
  }
  d_index = {di, dj, dk};
  return value;
}

// Value and index-space gradient of the tricubic interpolant at the clamped index u.
inline double catmull_rom(const float* data, const std::array<std::int64_t, 3>& size, const Eigen::Vector3d& u,
                          Eigen::Vector3d& d_index) {
  const AxisWeights wi = catmull_rom_weights(u[0], size[0]);
  const AxisWeights wj = catmull_rom_weights(u[1], size[1]);
  const AxisWeights wk = catmull_rom_weights(u[2], size[2]);
  const std::int64_t nx = size[0], nxy = size[0] * size[1];
  if (wi.count == 4 && wj.count == 4 && wk.count == 4)
    return tensor_sum<true>(data, nx, nxy, wi, wj, wk, d_index);
  return tensor_sum<false>(data, nx, nxy, wi, wj, wk, d_index);
}

}  // namespace

DistanceSample DistanceGrid::sample(const Eigen::Vector3d& world_mm,
                                    GridInterpolation interpolation) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!world_mm.allFinite()) return {nan, Eigen::Vector3d::Constant(nan)};

  const ImageGeometry& g = geometry;
  // index_from_world, inlined: the direction is orthonormal (validated), its inverse its transpose.
  const Eigen::Vector3d u_raw =
      (g.direction.transpose() * (world_mm - g.origin_mm)).cwiseQuotient(g.spacing_mm);
  Eigen::Vector3d u = u_raw;
  bool clamped[3];
  for (int a = 0; a < 3; ++a) clamped[a] = clamp_index(u[a], g.size[a]);

  Eigen::Vector3d d_index;  // d phi / d (i, j, k)
  double value = interpolation == GridInterpolation::CatmullRom
                     ? catmull_rom(distance_mm.data(), g.size, u, d_index)
                     : trilinear(distance_mm.data(), g.size, u, d_index);

  // index = diag(1/spacing) direction^T (p - origin), so d phi/d p = direction diag(1/spacing)
  // d phi/d index. Along clamped axes the clamped point does not move with p.
  Eigen::Vector3d d_local;  // derivative along each direction column, 1/mm
  Eigen::Vector3d offset_local;  // p minus the clamped point, along each direction column, mm
  bool outside = false;
  for (int a = 0; a < 3; ++a) {
    d_local[a] = clamped[a] ? 0.0 : d_index[a] / g.spacing_mm[a];
    offset_local[a] = (u_raw[a] - u[a]) * g.spacing_mm[a];
    outside = outside || clamped[a];
  }
  if (outside) {
    // The clamped point is the closest point of the grid's box, so p - clamped lies along the
    // clamped axes only and its unit vector completes the exact gradient of phi(clamped) + |p -
    // clamped| (orthogonal to the in-box part that remains in d_local).
    const double gap = offset_local.norm();
    if (gap > 0.0) {
      value += gap;
      d_local += offset_local / gap;
    }
  }
  return {value, g.direction * d_local};
}

void validate_distance_grid(const DistanceGrid& grid, std::string_view where) {
  grid.geometry.validate(where);
  const std::int64_t n = grid.geometry.voxel_count();
  if (static_cast<std::int64_t>(grid.distance_mm.size()) != n)
    fail(where, "voxels",
         std::to_string(grid.distance_mm.size()) + " values for " + std::to_string(n) + " voxels");
  const std::int64_t nx = grid.geometry.size[0], ny = grid.geometry.size[1];
  // A float is NaN or infinite when its exponent bits are all set: blocks are checked by OR-ing
  // that test (a loop the compiler vectorises, a fifth of the per-voxel branch's time), and
  // only a failing block is searched for its first offender.
  const float* data = grid.distance_mm.data();
  constexpr std::int64_t kBlock = 4096;
  for (std::int64_t b = 0; b < n; b += kBlock) {
    const std::int64_t e = std::min(n, b + kBlock);
    std::uint32_t bad = 0;
    for (std::int64_t m = b; m < e; ++m) {
      std::uint32_t bits;
      std::memcpy(&bits, data + m, sizeof bits);
      bad |= static_cast<std::uint32_t>((bits & 0x7f800000u) == 0x7f800000u);
    }
    if (!bad) continue;
    const std::int64_t m = std::find_if_not(data + b, data + e, [](float x) { return std::isfinite(x); }) - data;
    const float x = data[m];
    const std::string kind = std::isnan(x) ? "NaN" : (x > 0 ? "+inf" : "-inf");
    const std::int64_t i = m % nx, j = (m / nx) % ny, k = m / (nx * ny);
    fail(where, "voxels",
         kind + " at (" + std::to_string(i) + ", " + std::to_string(j) + ", " + std::to_string(k) + ")");
  }
}

}  // namespace endoproto
