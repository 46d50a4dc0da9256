#include "stages/centreline/lumen_voxels.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "formats/error.hpp"

namespace endoproto {

LumenVoxels build_lumen_voxels(const DistanceGrid& grid, std::string_view where) {
  LumenVoxels lumen;
  lumen.size = grid.geometry.size;
  const std::int64_t n = grid.geometry.voxel_count();
  const std::size_t words = static_cast<std::size_t>((n + 63) / 64);
  lumen.bits.assign(words, 0);
  lumen.rank.assign(words, 0);
  const float* phi = grid.distance_mm.data();
  // One pass over the grid: the lumen bits and, in the same loop the compiler vectorises, a flag
  // for NaN and infinities; the grid's own validation then names the first bad voxel, before any
  // other error. The rank is stored as it goes and checked at the end, so a lumen larger than
  // 32-bit ids can hold fails cleanly instead of being used wrapped.
  std::uint32_t bad = 0;
  std::int64_t total = 0;
  bool overflow = false;
  for (std::size_t w = 0; w < words; ++w) {
    overflow = overflow || total > std::numeric_limits<std::int32_t>::max();
    lumen.rank[w] = static_cast<std::uint32_t>(total);
    const std::int64_t start = static_cast<std::int64_t>(w) * 64;
    const float* p = phi + start;
    std::uint64_t word = 0;
    if (std::endian::native == std::endian::little && start + 64 <= n) {
      // 0/1 bytes from a vectorised compare, packed eight at a time by a multiplication that
      // gathers each byte's low bit into the top byte.
      std::uint8_t neg[64];
      std::uint32_t bad_here = 0;
      for (int b = 0; b < 64; ++b) {
        std::uint32_t u;
        std::memcpy(&u, p + b, sizeof u);
        bad_here |= static_cast<std::uint32_t>((u & 0x7f800000u) == 0x7f800000u);
        neg[b] = p[b] < 0.0f;
      }
      bad |= bad_here;
      for (int q = 0; q < 8; ++q) {
        std::uint64_t x;
        std::memcpy(&x, neg + 8 * q, sizeof x);
        word |= ((x * 0x0102040810204080ULL) >> 56) << (8 * q);
      }
    } else {
      for (std::int64_t b = 0; start + b < n; ++b) {
        std::uint32_t u;
        std::memcpy(&u, p + b, sizeof u);
        bad |= static_cast<std::uint32_t>((u & 0x7f800000u) == 0x7f800000u);
        word |= static_cast<std::uint64_t>(p[b] < 0.0f) << b;
      }
    }
    lumen.bits[w] = word;
    total += LumenVoxels::popcount(word);
  }
  if (bad) validate_distance_grid(grid, where);
  if (overflow || total > std::numeric_limits<std::int32_t>::max())
    fail(where, "voxels", "lumen of more than 2^31 voxels is not supported");
  lumen.linear.reserve(static_cast<std::size_t>(total));
  lumen.depth_mm.reserve(static_cast<std::size_t>(total));
  for (std::size_t w = 0; w < words; ++w) {
    std::uint64_t word = lumen.bits[w];
    while (word) {
      const int b = __builtin_ctzll(word);
      const std::int64_t m = static_cast<std::int64_t>(w) * 64 + b;
      lumen.linear.push_back(m);
      lumen.depth_mm.push_back(-phi[m]);
      word &= word - 1;
    }
  }
  return lumen;
}

Neighbourhood make_neighbourhood(const std::array<std::int64_t, 3>& size, const Eigen::Vector3d& spacing_mm) {
  Neighbourhood nb;
  nb.size = size;
  int s = 0;
  for (int dk = -1; dk <= 1; ++dk)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        if (di == 0 && dj == 0 && dk == 0) continue;
        nb.offset[s] = {di, dj, dk};
        nb.linear_offset[s] = di + size[0] * (dj + size[1] * dk);
        nb.length_mm[s] = std::sqrt(di * di * spacing_mm[0] * spacing_mm[0] +
                                    dj * dj * spacing_mm[1] * spacing_mm[1] +
                                    dk * dk * spacing_mm[2] * spacing_mm[2]);
        ++s;
      }
  return nb;
}

LumenComponents label_components(const LumenVoxels& lumen) {
  LumenComponents c;
  const std::int64_t n = lumen.count();
  c.label.assign(static_cast<std::size_t>(n), -1);
  const Neighbourhood nb = make_neighbourhood(lumen.size, Eigen::Vector3d::Ones());
  std::vector<std::int32_t> stack;
  for (std::int32_t seed = 0; seed < n; ++seed) {
    if (c.label[seed] >= 0) continue;
    const std::int32_t comp = static_cast<std::int32_t>(c.voxels.size());
    std::int64_t count = 0;
    c.label[seed] = comp;
    stack.push_back(seed);
    while (!stack.empty()) {
      const std::int32_t v = stack.back();
      stack.pop_back();
      ++count;
      for_each_lumen_neighbour(lumen, nb, v, [&](std::int32_t w, int) {
        if (c.label[w] < 0) {
          c.label[w] = comp;
          stack.push_back(w);
        }
      });
    }
    c.voxels.push_back(count);
  }
  return c;
}

}  // namespace endoproto
