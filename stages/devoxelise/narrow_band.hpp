// Exact distances to the surface mesh near the wall (the narrow band), in the project frame
// (LPS, mm), so that the distance grid's zero level set is the mesh itself.
//
// Closest points come from Embree 3's BVH through rtcPointQuery with our own closest-point-on-
// triangle callback (Ericson 2005, 5.1.5), which shrinks the query radius as it finds closer
// triangles; positions are kept in double, the BVH in float around the mesh's centre, with a
// query margin covering the float rounding. The inside/outside sign is that of the angle-
// weighted pseudo-normal at the closest feature (face, edge or vertex; Baerentzen & Aanaes
// 2005), which is exact for a closed, consistently oriented mesh.
// Embree appears in narrow_band.cpp only.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "formats/image_geometry.hpp"
#include "formats/mesh.hpp"
#include "stages/devoxelise/parallel.hpp"
#include "stages/devoxelise/signed_distance.hpp"

namespace endoproto {

class MeshDistance {
 public:
  // Builds the BVH over `mesh` (closed, oriented counter-clockwise from outside, as the
  // iso-surface gives it) with at most `threads` Embree threads. Keeps its own copy of the mesh.
  MeshDistance(const SurfaceMesh& mesh, int threads);
  ~MeshDistance();
  MeshDistance(const MeshDistance&) = delete;
  MeshDistance& operator=(const MeshDistance&) = delete;

  struct Closest {
    bool found = false;      // a face lies within the search radius
    double distance_mm = std::numeric_limits<double>::infinity();  // unsigned
    Eigen::Vector3d point = Eigen::Vector3d::Zero();                // on the mesh, LPS mm
    std::int32_t face = -1;
    int sign = 0;            // +1 outside the lumen, -1 inside (pseudo-normal), 0 on the mesh
  };

  // Closest point of the mesh to `p` within `radius_mm`. Safe to call from many threads.
  Closest closest(const Eigen::Vector3d& p,
                  double radius_mm = std::numeric_limits<double>::infinity()) const;

  struct Impl;  // Embree scene and the mesh copy; opaque

 private:
  std::unique_ptr<Impl> impl_;
};

struct BandOptions {
  double band_mm = 0.0;         // grid points closer than this to the mesh get exact values
  bool sign_from_mask = false;  // sign from the kGridInside bit (the grid is the mask's own)
                                // instead of the pseudo-normal
  // Band points farther than this from the mesh are where the kGridInside bit is trusted; the
  // sign disagreements are counted there. 0 when the grid is the mask's own; about a scan
  // voxel's half-diagonal when the bit comes from the nearest scan voxel.
  double mask_reliable_beyond_mm = 0.0;
  int threads = 0;
};

struct BandStats {
  std::int64_t candidates = 0;          // grid points queried
  std::int64_t exact_points = 0;        // within the band: exact values known
  std::int64_t sign_disagreements = 0;  // band points (farther from the mesh than 1e-6 mm and
                                        // than mask_reliable_beyond_mm) where the kGridInside
                                        // bit and the pseudo-normal disagree
};

// Finds every point of `grid` within band_mm of the mesh, sets kGridExact in cls there and
// appends it to `band` with its exact signed distance and closest mesh point
// (signed_distance.hpp). Candidates are the points within a per-axis box of (band + longest
// edge) around the cells holding mesh vertices, a superset of the band found by a separable
// dilation (linear time) rather than by rasterising triangles.
BandStats correct_narrow_band(const MeshDistance& distance_to_mesh, const SurfaceMesh& mesh,
                              const ImageGeometry& grid, std::vector<std::uint8_t>& cls,
                              BandPoints& band, const BandOptions& options,
                              const ProgressFn& progress = {});

}  // namespace endoproto
