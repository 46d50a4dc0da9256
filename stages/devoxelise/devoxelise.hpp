// The devoxelise stage: an MRI (or any scalar) volume -> the lumen mask, a watertight surface
// mesh of the duct and a signed-distance grid whose zero level set is that mesh.
//
//   intensities --(Gaussian, mm)--> (Otsu or iso) --> phi < 0 inside --> 26-connected component
//   with holes filled (segment.hpp) --> marching cubes on phi restricted to it, closed by caps
//   (isosurface.hpp) --> optional CGAL clean-up (mesh_cleanup.hpp) --> exact distances to the
//   mesh in a narrow band (narrow_band.hpp) --> exact separable EDT carrying them outwards
//   (signed_distance.hpp).
//
// Frames and units: everything in the project frame (LPS, mm). The distance grid has the
// scan's direction, covers the scan plus one voxel on every side (where the caps lie), and is
// NEGATIVE INSIDE the lumen. The library opens no file and prints nothing.
#pragma once

#include <Eigen/Core>
#include <array>
#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "formats/distance_grid.hpp"
#include "formats/mesh.hpp"
#include "formats/volume.hpp"
#include "stages/devoxelise/isosurface.hpp"
#include "stages/devoxelise/mesh_cleanup.hpp"
#include "stages/devoxelise/mesh_measures.hpp"
#include "stages/devoxelise/narrow_band.hpp"
#include "stages/devoxelise/parallel.hpp"
#include "stages/devoxelise/seeded_segment.hpp"
#include "stages/devoxelise/segment.hpp"

namespace endoproto {

struct DevoxeliseParams {
  std::optional<double> iso;                 // intensity of the wall; none: Otsu
  InsideSide inside = InsideSide::Above;     // bright lumen; Below for a level set at iso 0
  std::optional<Eigen::Vector3d> seed_mm;    // LPS mm; none: the largest component
  // Seeded segmentation (seeded_segment.hpp) instead of a threshold: two or more LPS mm points,
  // the first at the source; excludes iso and seed_mm. Its smoothing is smooth_sigma_mm, 1 mm
  // when that is 0.
  std::vector<Eigen::Vector3d> seeds_mm;
  std::optional<std::array<double, 2>> window;  // the seeded core window LO, HI; none: from the seeds
  double smooth_sigma_mm = 0.0;              // Gaussian pre-smoothing, 0 = none
  std::optional<double> grid_spacing_mm;     // isotropic grid spacing; none: the scan's own
  std::optional<double> band_mm;             // exact band half-width; none: 3 grid voxels
                                             // (at least half a grid and scan cell diagonal)
  bool cleanup = false;                      // run mesh_cleanup with cleanup_options
  MeshCleanupOptions cleanup_options;
  int threads = 0;                           // 0: hardware concurrency
  std::string where = "volume";              // names the input in error messages
};

struct StepTime {
  std::string step;
  double seconds = 0.0;
};

// Times the stage's named steps into `out` and reports each one's start and end to `progress`.
class StepClock {
 public:
  StepClock(std::vector<StepTime>& out, const ProgressFn& progress) : out_(out), progress_(progress) {}
  void start(const char* step) {
    step_ = step;
    t0_ = std::chrono::steady_clock::now();
    if (progress_) progress_(step_, 0.0);
  }
  void stop() {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    out_.push_back({step_, s});
    if (progress_) progress_(step_, 1.0);
  }

 private:
  std::vector<StepTime>& out_;
  const ProgressFn& progress_;
  std::string step_;
  std::chrono::steady_clock::time_point t0_;
};

struct DevoxeliseReport {
  // Input.
  ImageGeometry scan;
  PixelType pixel_type = PixelType::Float32;
  double data_min = 0.0, data_max = 0.0;
  // Parameters as resolved.
  double iso = 0.0;
  bool iso_from_otsu = false;
  InsideSide inside = InsideSide::Above;
  std::optional<Eigen::Vector3d> seed_mm;
  double smooth_sigma_mm = 0.0;
  double band_mm = 0.0;
  int threads = 1;
  // Segmentation.
  std::optional<SeededSegmentReport> seeded;  // with seeds_mm; iso is then the edge level
  SegmentCounts counts;
  double voxel_volume_mm3 = 0.0;
  double lumen_volume_mm3 = 0.0;  // kept voxels x voxel volume
  // Surface.
  IsosurfaceStats isosurface;
  std::optional<MeshCleanupReport> cleanup;
  MeshMeasures mesh;
  // Distance grid.
  ImageGeometry grid;
  bool grid_is_scan_grid = true;  // the padded scan grid (no resampling)
  BandStats band;
  double grid_min_mm = 0.0, grid_max_mm = 0.0;
  std::vector<StepTime> timings;
};

struct DevoxeliseResult {
  Volume mask;           // uint8 0/1 on the scan grid: the kept component with holes filled
  SurfaceMesh mesh;      // closed, 2-manifold, outward; face_labels 1 on caps
  DistanceGrid grid;     // signed distance, mm, negative inside
  DevoxeliseReport report;
};

// Runs the stage. The volume is taken by value so that a caller who moves it in lets the stage
// reuse its float32 buffer (peak memory). Throws FormatError(params.where, field, ...) on bad
// input: NaN or infinite voxels ("voxels"), an iso value outside the data range ("iso"), an
// empty segmentation ("iso"), a seed outside the volume or in no component ("seed"), a band
// narrower than half a voxel's diagonal ("band"), a grid beyond the voxel limit
// ("grid-spacing").
DevoxeliseResult devoxelise(Volume volume, const DevoxeliseParams& params,
                            const ProgressFn& progress = {});

}  // namespace endoproto
