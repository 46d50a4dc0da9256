// Step 3 of the centreline: the minimal paths joined into a tree (centreline_steps.hpp).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "stages/centreline/centreline_steps.hpp"

namespace endoproto::centreline_steps {

std::vector<Path> join_paths_into_tree(const DistanceGrid& grid, const LumenVoxels& lumen, const PathField& paths_field,
                                       std::vector<EndRecord>& targets) {
  const ImageGeometry& g = grid.geometry;
  const double h = g.spacing_mm.minCoeff();
  std::vector<Path> paths;
  std::vector<std::int32_t> owner_path(static_cast<std::size_t>(lumen.count()), -1);
  std::vector<std::int32_t> owner_index(static_cast<std::size_t>(lumen.count()), -1);
  auto capture = [&](int p, std::size_t from) {
    const std::vector<std::int32_t>& vox = paths[p].voxels;
    std::vector<std::int32_t> part(vox.begin() + static_cast<std::ptrdiff_t>(from), vox.end());
    mark_balls(grid, lumen, part, [&](std::int32_t v) { return 0.5 * double(lumen.depth_mm[v]) + h; },
               [&](std::int32_t w, std::size_t q) {
                 if (owner_path[w] < 0) {
                   owner_path[w] = p;
                   owner_index[w] = static_cast<std::int32_t>(from + q);
                 }
               });
  };
  for (std::size_t t = 0; t < targets.size(); ++t) {
    std::vector<std::int32_t> raw = backtrack(paths_field, targets[t].end.voxel);
    std::reverse(raw.begin(), raw.end());
    Path p;
    p.end = static_cast<int>(t);
    if (paths.empty()) {
      p.voxels = raw;
      paths.push_back(p);
      capture(0, 0);
      continue;
    }
    int q = static_cast<int>(raw.size()) - 1;
    while (q >= 0 && owner_path[raw[q]] < 0) --q;
    if (q < 0) q = 0;  // unreachable: the source voxel is always captured by the first path
    const int parent = std::max(0, owner_path[raw[q]]);
    // The ball that captured raw[q] is centred up to a few voxels along the parent from the
    // parent voxel nearest to it, which is where the child joins.
    const std::vector<std::int32_t>& pv = paths[parent].voxels;
    const int centre = std::max(0, owner_index[raw[q]]);
    const Eigen::Vector3d at = voxel_position(g, lumen, raw[q]);
    int nearest = centre;
    double best_d = INFINITY;
    const int window = 4 * static_cast<int>(std::ceil((0.5 * lumen.depth_mm[pv[centre]] + h) / h)) + 2;
    for (int k = std::max(0, centre - window); k < std::min<int>(static_cast<int>(pv.size()), centre + window + 1); ++k) {
      const double d = (voxel_position(g, lumen, pv[k]) - at).squaredNorm();
      if (d < best_d) {
        best_d = d;
        nearest = k;
      }
    }
    const std::int32_t join_voxel = pv[nearest];
    if (q == static_cast<int>(raw.size()) - 1 && targets[t].end.kind != EndKind::Given) {
      targets[t].rep.used = false;
      targets[t].rep.note = "within the capture zone of an earlier branch";
      continue;
    }
    p.parent = parent;
    p.voxels.push_back(join_voxel);
    p.voxels.insert(p.voxels.end(), raw.begin() + q + 1, raw.end());
    if (p.voxels.size() < 2) p.voxels.push_back(raw.back());
    paths.push_back(p);
    capture(static_cast<int>(paths.size()) - 1, 1);
  }
  return paths;
}

}  // namespace endoproto::centreline_steps
