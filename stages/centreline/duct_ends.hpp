// Duct openings: where the lumen leaves the scanned volume. Two sources of evidence, merged:
//   - lumen voxels on the grid's border faces or one voxel in (a grid padded by a voxel beyond
//     the scan), clustered (26-connected among those voxels);
//   - cap faces of a devoxelised mesh (face_labels == 1), clustered by shared vertices: a grid
//     padded beyond the scan has no lumen on its border, but its mesh still marks the openings.
// Positions are LPS mm.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "formats/distance_grid.hpp"
#include "formats/mesh.hpp"
#include "stages/centreline/lumen_voxels.hpp"

namespace endoproto {

enum class EndKind {
  Opening,  // the lumen crosses the grid's border: the line runs to the border
  Cap,      // a mesh cap closes the lumen: the line runs to the cap's plane
  Blind,    // a blind tip found as the farthest uncovered voxel: the line ends at the cap centre
  Given,    // a point given by the caller: the line ends there
};

const char* end_kind_name(EndKind k);  // "opening", "cap", "blind", "given"

struct DuctEnd {
  EndKind kind = EndKind::Opening;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // cluster or cap centroid, given point
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();       // caps: unit, out of the lumen
  double radius_mm = 0.0;     // section radius at the border, or equivalent cap radius
  std::int32_t voxel = -1;    // lumen voxel the minimal path ends at (nearest the centre)
  std::int64_t border_voxels = 0;  // size of the border cluster, 0 for caps
};

// Border clusters and mesh caps (mesh may be null). A cap whose centroid has no lumen voxel
// within its radius plus two voxels is skipped (with a note in `notes`); a border cluster closer
// to a cap than the cap's radius plus two voxels is the same opening, kept once as the cap.
std::vector<DuctEnd> find_openings(const DistanceGrid& grid, const LumenVoxels& lumen,
                                   const SurfaceMesh* mesh, std::vector<std::string>& notes);

// The lumen voxel nearest to p (LPS mm) among those within `radius_mm`; -1 if none.
std::int32_t nearest_lumen_voxel(const DistanceGrid& grid, const LumenVoxels& lumen,
                                 const Eigen::Vector3d& p, double radius_mm);

}  // namespace endoproto
