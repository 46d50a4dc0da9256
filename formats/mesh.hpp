// SurfaceMesh: an indexed triangle mesh in the project frame (LPS, mm).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

namespace endoproto {

struct SurfaceMesh {
  std::vector<Eigen::Vector3d> vertices;            // #V positions, LPS mm
  std::vector<std::array<std::int32_t, 3>> faces;    // #F triangles, indices into vertices,
                                                     // counter-clockwise seen from outside
  // Optional, empty or one per face: 0 = wall, 1 = cap closing the mesh where the duct leaves the
  // scanned volume (used to find duct openings). Written to/read from .vtp cell data "FaceLabel"
  // and .ply face property "label"; other formats drop it.
  std::vector<std::int32_t> face_labels;
  // Optional, empty or one per face: the source model's own face ids (SimVascular's
  // "ModelFaceID", VMTK's "CellEntityIds" cell data of .vtp and legacy .vtk files): the wall and
  // each cap have their own id. Read only: consumers turn them into face_labels, writers of
  // other formats than .vtk drop them.
  std::vector<std::int32_t> face_groups;
  // Optional, empty or one per vertex: unit normals (LPS).
  std::vector<Eigen::Vector3d> vertex_normals;

  bool empty() const { return faces.empty(); }
};

// Throws FormatError(where, ...) on out-of-range indices, non-finite coordinates, or optional
// arrays whose size matches neither 0 nor their element count.
void validate_mesh(const SurfaceMesh& m, std::string_view where);

// Applies the LPS<->RAS flip to positions and normals (flips x and y: a rotation by pi about z,
// so orientation and winding are preserved).
void convert_mesh_frame(SurfaceMesh& m, bool flip_xy);

}  // namespace endoproto
