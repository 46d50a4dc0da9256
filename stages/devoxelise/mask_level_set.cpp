#include "stages/devoxelise/mask_level_set.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "formats/error.hpp"
#include "stages/devoxelise/parallel.hpp"
#include "stages/devoxelise/signed_distance.hpp"

namespace endoproto {

namespace {

using Box = std::array<std::array<std::int64_t, 2>, 3>;  // [axis][lo, hi) in mask indices

Box mask_box(const Volume& mask, int margin, const std::string& where) {
  const auto& n = mask.geometry.size;
  Box b{{{n[0], 0}, {n[1], 0}, {n[2], 0}}};
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        if (mask.value(mask.geometry.linear_index(i, j, k)) == 0.0) continue;
        const std::int64_t ijk[3] = {i, j, k};
        for (int a = 0; a < 3; ++a) {
          b[a][0] = std::min(b[a][0], ijk[a]);
          b[a][1] = std::max(b[a][1], ijk[a] + 1);
        }
      }
  if (b[0][1] == 0) fail(where, "mask", "no voxel is set");
  for (int a = 0; a < 3; ++a) {
    b[a][0] = std::max<std::int64_t>(0, b[a][0] - margin);
    b[a][1] = std::min<std::int64_t>(n[a], b[a][1] + margin);
  }
  return b;
}

// The voxels whose value may change (within `band` mm of the mask's boundary) and their six
// neighbours' indices, the border replicated (a neighbour outside the box is the voxel itself).
struct Band {
  std::vector<std::int64_t> index;
  std::vector<std::array<std::int64_t, 6>> neighbours;
};
Band band_voxels(const std::vector<float>& phi, const ImageGeometry& g, float band) {
  Band b;
  const auto& n = g.size;
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const std::int64_t c = g.linear_index(i, j, k);
        if (!(std::abs(phi[static_cast<size_t>(c)]) <= band)) continue;
        b.index.push_back(c);
        b.neighbours.push_back({i > 0 ? c - 1 : c, i + 1 < n[0] ? c + 1 : c, j > 0 ? c - n[0] : c,
                                j + 1 < n[1] ? c + n[0] : c, k > 0 ? c - n[0] * n[1] : c,
                                k + 1 < n[2] ? c + n[0] * n[1] : c});
      }
  return b;
}

// phi += step * (discrete Laplacian of phi, in index units) at the band's voxels.
void laplacian_step(std::vector<float>& phi, const Band& b, float step, std::vector<float>& lap, int threads) {
  const auto count = static_cast<std::int64_t>(b.index.size());
  parallel_for(count, 4096, threads, [&](std::int64_t begin, std::int64_t end) {
    for (std::int64_t t = begin; t < end; ++t) {
      const auto& nb = b.neighbours[static_cast<size_t>(t)];
      float sum = -6.0f * phi[static_cast<size_t>(b.index[static_cast<size_t>(t)])];
      for (const std::int64_t q : nb) sum += phi[static_cast<size_t>(q)];
      lap[static_cast<size_t>(t)] = sum;
    }
  });
  parallel_for(count, 4096, threads, [&](std::int64_t begin, std::int64_t end) {
    for (std::int64_t t = begin; t < end; ++t) phi[static_cast<size_t>(b.index[static_cast<size_t>(t)])] += step * lap[static_cast<size_t>(t)];
  });
}

}  // namespace

Volume mask_level_set(const Volume& mask, const MaskLevelSetOptions& options, const std::string& where) {
  validate_volume(mask, where);
  const Box box = mask_box(mask, std::max(1, options.margin_voxels), where);
  ImageGeometry g = mask.geometry;
  for (int a = 0; a < 3; ++a) g.size[a] = box[a][1] - box[a][0];
  g.origin_mm = mask.geometry.world_from_index(Eigen::Vector3d(box[0][0], box[1][0], box[2][0]));

  std::vector<std::uint8_t> inside(static_cast<size_t>(g.voxel_count()));
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        inside[static_cast<size_t>(g.linear_index(i, j, k))] =
            mask.value(i + box[0][0], j + box[1][0], k + box[2][0]) != 0.0;

  const int threads = resolve_threads(options.threads);
  const double s_min = g.spacing_mm.minCoeff(), s_max = g.spacing_mm.maxCoeff();
  const float margin = static_cast<float>(options.margin_fraction * s_min);
  std::vector<float> phi = signed_edt(inside, g, threads);
  // A side with no seed at all (the mask fills the box) gets +-infinity: any large value will do.
  const float cap = static_cast<float>(4.0 * s_max * (options.band_voxels + 1));
  for (float& x : phi) x = std::clamp(x, -cap, cap);
  // From the distance to the nearest centre across to the distance to the surface half-way there:
  // the boundary voxels at +-half a spacing. Without the shift, the shell outside a convex
  // structure, larger than the shell inside, pulls its surface in (a ball lost 2.2 % of its
  // volume instead of 1.2 %).
  const float half = static_cast<float>(0.5 * s_min);
  for (float& x : phi) x -= x > 0 ? half : -half;
  const double s_mean = std::cbrt(g.spacing_mm.prod());
  const Band band = band_voxels(phi, g, static_cast<float>(options.band_voxels * s_mean));

  // Projected gradient descent on E = 1/2 |L phi|^2 (L the discrete Laplacian): each step is the
  // pair phi + lambda L phi, then minus lambda L of that, which is phi - lambda^2 L^2 phi exactly
  // (Taubin's lambda|mu pair with mu = -lambda), stable for lambda^2 * 12^2 < 2; then every band
  // voxel is put back on its side.
  constexpr float kLambda = 0.1f;
  std::vector<float> lap(band.index.size());
  const auto project = [&] {
    parallel_for(static_cast<std::int64_t>(band.index.size()), 1 << 14, threads, [&](std::int64_t b, std::int64_t e) {
      for (std::int64_t t = b; t < e; ++t) {
        const auto n = static_cast<size_t>(band.index[static_cast<size_t>(t)]);
        phi[n] = inside[n] ? std::min(phi[n], -margin) : std::max(phi[n], margin);
      }
    });
  };
  project();
  for (int it = 0; it < options.iterations; ++it) {
    laplacian_step(phi, band, kLambda, lap, threads);
    laplacian_step(phi, band, -kLambda, lap, threads);
    project();
  }
  Volume out;
  out.geometry = g;
  out.voxels = std::move(phi);
  return out;
}

}  // namespace endoproto
