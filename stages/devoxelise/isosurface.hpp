// Iso-surface of a segmented lumen: a closed, 2-manifold, consistently oriented triangle mesh at
// sub-voxel precision, in the project frame (LPS, mm).
//
// Method: marching cubes on the padded mask's grid, with the cell topology fixed by the mask and
// the vertex positions by the signed field phi (negative inside):
//  - one vertex per grid edge whose two ends differ in the mask, placed where the linear
//    interpolant of phi vanishes (clamped to [1e-3, 1 - 1e-3] of the edge, so no two vertices
//    coincide and no triangle is degenerate); cells share edge vertices, so welding is exact;
//  - the cell table is generated, not typed: on every cube face the boundary segments follow
//    from the face's corners alone (both cells sharing a face see the same segments, hence no
//    cracks), with ambiguous faces resolved by joining the inside corners; the segments close
//    into loops, each triangulated as a disk, except the cube with two body-diagonal inside
//    corners, whose two loops are joined by a tunnel. This realises the (26, 6) connectivity
//    pair of the segmentation (Lachaud & Montanvert 2000), so a 26-connected lumen with its holes
//    filled gives exactly one closed surface. Each loop is fanned from a vertex whose diagonals
//    join no two vertices of one cube face (the neighbouring cell could join those too);
//  - the padding layer of the mask is background and its phi mirrors the border voxels
//    (|phi|), so the duct is closed half a voxel beyond the last voxel centre, at the scan's
//    boundary. Triangles of cells that touch the padding are caps: face_labels = 1, else 0;
//  - faces are counter-clockwise seen from outside the lumen (normals point out of it), also
//    for direction matrices with a negative determinant;
//  - parallel over slabs of k; vertex and face numbering is fixed by prefix sums over grid rows,
//    so the mesh is identical for any thread count.
// Vertices are ordered by grid row (k, then j), then i, then edge axis x, y, z.
#pragma once

#include <cstdint>
#include <vector>

#include "formats/image_geometry.hpp"
#include "formats/mesh.hpp"
#include "stages/devoxelise/parallel.hpp"
#include "stages/devoxelise/segment.hpp"

namespace endoproto {

struct IsosurfaceStats {
  std::int64_t vertices = 0;
  std::int64_t cap_faces = 0;
};

// `phi`: the signed field on the scan grid `geometry` (negative inside); `mask`: the lumen on
// the same grid padded by one voxel (segment.hpp). Where the mask differs across an edge the
// inside end must have phi < 0 and the outside end phi >= 0 (segment_lumen guarantees it); an
// edge that breaks this gets its vertex at its midpoint.
SurfaceMesh extract_isosurface(const std::vector<float>& phi, const ImageGeometry& geometry,
                               const PaddedMask& mask, int threads,
                               IsosurfaceStats* stats = nullptr, const ProgressFn& progress = {});

}  // namespace endoproto
