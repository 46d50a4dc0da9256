// Minimal paths through the lumen from one source voxel: Dijkstra over the 26-neighbourhood of the
// lumen voxels (a discrete stand-in for fast marching with the same minimal paths up to the
// grid's metrication error, which the sub-voxel centring removes afterwards).
//
// Edge cost from voxel a to b: length_mm(a, b) * (w(a) + w(b)) / 2 with a per-voxel weight w
// (1 everywhere gives the geodesic length in mm). The queue is an indexed heap holding each voxel
// at most once, so memory is bounded by the lumen's voxel count and the run ends after at most N
// settlements whatever the input.
#pragma once

#include <cstdint>
#include <vector>

#include "stages/centreline/lumen_voxels.hpp"

namespace endoproto {

struct PathField {
  std::vector<double> cost;            // per lumen voxel; +inf where unreachable from the source
  std::vector<std::int32_t> parent;    // per lumen voxel; -1 at the source and where unreachable
};

// `weight`: one value > 0 per lumen voxel, or empty for unit weights.
PathField minimal_paths(const LumenVoxels& lumen, const Eigen::Vector3d& spacing_mm,
                        std::int32_t source, const std::vector<float>& weight);

// Geodesic distance (mm) through the lumen from the source, by Dial's bucket queue over edge
// lengths quantised to 1/8 of the smallest spacing: O(N), within about 3 % of the 26-neighbour
// path length (itself a metrication of the Euclidean one); used to order voxels farthest first.
// `parent` is filled as for minimal_paths.
PathField geodesic_distances(const LumenVoxels& lumen, const Eigen::Vector3d& spacing_mm, std::int32_t source);

// Voxels from `from` back to the source (both included). Empty when `from` is unreachable. The
// walk is bounded by the lumen's voxel count, so a corrupt parent array cannot loop forever.
std::vector<std::int32_t> backtrack(const PathField& field, std::int32_t from);

// The centring weight of the minimal paths: w = (h / (depth + h/2))^2 with h the smallest spacing,
// as in TEASAR's penalised distance field: a step near the wall costs up to (2R/h)^2 times a step
// on the axis of a tube of radius R, so the paths hug the medial axis.
std::vector<float> centring_weight(const LumenVoxels& lumen, double min_spacing_mm);

}  // namespace endoproto
