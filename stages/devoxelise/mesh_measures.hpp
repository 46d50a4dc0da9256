// Measures and topological checks of a triangle mesh (LPS, mm): what the devoxelise report
// states and what the tests demand of a duct surface (closed, 2-manifold, oriented, one piece).
#pragma once

#include <cstdint>

#include "formats/mesh.hpp"

namespace endoproto {

struct MeshMeasures {
  std::int64_t vertices = 0;             // referenced vertices
  std::int64_t unreferenced_vertices = 0;
  std::int64_t faces = 0;
  std::int64_t edges = 0;                // undirected
  double area_mm2 = 0.0;
  // Signed volume enclosed by the faces (divergence theorem), mm^3: positive when the faces are
  // counter-clockwise seen from outside. Meaningful only for a closed mesh.
  double enclosed_volume_mm3 = 0.0;
  std::int64_t boundary_edges = 0;       // edges of one face
  std::int64_t nonmanifold_edges = 0;    // edges of three or more faces
  std::int64_t misoriented_edges = 0;    // two-face edges traversed the same way by both faces
  std::int64_t nonmanifold_vertices = 0; // referenced vertices whose faces form more than one fan
  std::int64_t degenerate_faces = 0;     // repeated index, or area below 1e-12 of the longest
                                         // edge squared
  std::int64_t euler_characteristic = 0; // V - E + F over referenced vertices
  std::int64_t components = 0;           // connected through shared vertices
  std::int64_t cap_faces = 0;            // face_labels == 1

  // Watertight and 2-manifold, consistently oriented, no degenerate face.
  bool closed_manifold() const {
    return faces > 0 && boundary_edges == 0 && nonmanifold_edges == 0 && misoriented_edges == 0 &&
           nonmanifold_vertices == 0 && degenerate_faces == 0;
  }
  // Genus of a closed orientable manifold with `components` pieces: (2 components - chi) / 2.
  std::int64_t genus() const { return (2 * components - euler_characteristic) / 2; }
};

MeshMeasures measure_mesh(const SurfaceMesh& mesh);

}  // namespace endoproto
