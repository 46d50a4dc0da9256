// The lumen of a DistanceGrid as a sparse voxel set: the voxels whose signed distance is negative,
// numbered 0..N-1 in memory order (i fastest). Per-voxel work arrays of the centreline stage then
// cost N entries instead of the grid's voxel count: a 512^3 grid holds 134M voxels, its duct
// typically one or two million.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "formats/distance_grid.hpp"

namespace endoproto {

struct LumenVoxels {
  std::array<std::int64_t, 3> size{0, 0, 0};  // grid voxel counts along i, j, k
  // One bit per grid voxel (set: lumen) and, per 64-bit word, the number of lumen voxels before
  // it: the id of a voxel is then one popcount away (about 0.19 bytes per grid voxel).
  std::vector<std::uint64_t> bits;
  std::vector<std::uint32_t> rank;
  std::vector<std::int64_t> linear;   // grid linear index of each lumen voxel
  std::vector<float> depth_mm;        // -distance of each lumen voxel: > 0, mm

  std::int64_t count() const { return static_cast<std::int64_t>(linear.size()); }

  // Id of the voxel at a grid linear index, -1 when it is not lumen.
  std::int32_t id(std::int64_t linear_index) const {
    const std::uint64_t word = bits[static_cast<std::size_t>(linear_index >> 6)];
    const std::uint64_t bit = std::uint64_t{1} << (linear_index & 63);
    if (!(word & bit)) return -1;
    return static_cast<std::int32_t>(rank[static_cast<std::size_t>(linear_index >> 6)] + popcount(word & (bit - 1)));
  }
  // Without -mpopcnt the builtin is a library call; this stays inline either way.
  static std::uint32_t popcount(std::uint64_t x) {
#if defined(__POPCNT__)
    return static_cast<std::uint32_t>(__builtin_popcountll(x));
#else
    x = x - ((x >> 1) & 0x5555555555555555ULL);
    x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
    x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0FULL;
    return static_cast<std::uint32_t>((x * 0x0101010101010101ULL) >> 56);
#endif
  }
  std::int32_t id(std::int64_t i, std::int64_t j, std::int64_t k) const {
    if (i < 0 || j < 0 || k < 0 || i >= size[0] || j >= size[1] || k >= size[2]) return -1;
    return id(i + size[0] * (j + size[1] * k));
  }
  std::array<std::int64_t, 3> index(std::int32_t voxel) const {
    const std::int64_t m = linear[static_cast<std::size_t>(voxel)];
    return {m % size[0], (m / size[0]) % size[1], m / (size[0] * size[1])};
  }
  // Within `margin` voxels of the grid's border. A grid padded by one voxel beyond the scan (as
  // devoxelised grids are, the duct closed by caps half a voxel beyond the scan's last voxels)
  // has its openings one voxel in from the border.
  bool near_border(std::int32_t voxel, int margin = 1) const {
    const auto v = index(voxel);
    for (int a = 0; a < 3; ++a)
      if (v[a] <= margin || v[a] >= size[a] - 1 - margin) return true;
    return false;
  }
};

// The grid's geometry and buffer size must be valid; its values are checked here, in the same
// pass (FormatError(where, "voxels", ...) naming the first NaN or infinite voxel). Lumen ids are
// 32-bit: a grid whose lumen holds 2^31 voxels or more is refused the same way.
LumenVoxels build_lumen_voxels(const DistanceGrid& grid, std::string_view where);

// The 26-neighbourhood of a grid: index and linear offsets and the Euclidean length (mm) of each
// step; spacing may be anisotropic, the direction matrix is orthonormal so it does not change
// lengths.
struct Neighbourhood {
  std::array<std::int64_t, 3> size{0, 0, 0};
  std::array<std::array<int, 3>, 26> offset;
  std::array<std::int64_t, 26> linear_offset;
  std::array<double, 26> length_mm;
};
Neighbourhood make_neighbourhood(const std::array<std::int64_t, 3>& size, const Eigen::Vector3d& spacing_mm);

// Calls f(neighbour_id, step_index) for every lumen neighbour of a lumen voxel.
template <class F>
inline void for_each_lumen_neighbour(const LumenVoxels& lumen, const Neighbourhood& nb,
                                     std::int32_t voxel, F&& f) {
  const std::int64_t m = lumen.linear[static_cast<std::size_t>(voxel)];
  const std::int64_t nx = nb.size[0], ny = nb.size[1], nz = nb.size[2], nxy = nx * ny;
  const std::int64_t k = m / nxy, rest = m - k * nxy, j = rest / nx, i = rest - j * nx;
  const bool interior = i > 0 && j > 0 && k > 0 && i < nx - 1 && j < ny - 1 && k < nz - 1;
  for (int s = 0; s < 26; ++s) {
    if (!interior) {
      const std::int64_t a = i + nb.offset[s][0], b = j + nb.offset[s][1], c = k + nb.offset[s][2];
      if (a < 0 || b < 0 || c < 0 || a >= nx || b >= ny || c >= nz) continue;
    }
    const std::int32_t n = lumen.id(m + nb.linear_offset[s]);
    if (n >= 0) f(n, s);
  }
}

// 26-connected components of the lumen: component id per voxel, and the voxel count of each.
struct LumenComponents {
  std::vector<std::int32_t> label;
  std::vector<std::int64_t> voxels;
};
LumenComponents label_components(const LumenVoxels& lumen);

}  // namespace endoproto
