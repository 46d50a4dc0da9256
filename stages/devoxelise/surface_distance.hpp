// A surface model in (a SimVascular, VMTK, 3D Slicer or CAD mesh of the lumen) -> the closed,
// capped duct mesh and its signed-distance grid, as the devoxelise stage gives them for a scan.
//
//   model (unit -> mm) --> caps: the source's face groups that are flat, or flat boundary loops
//   closed by a fan and labelled caps (face label 1), small holes patched --> closed pieces other
//   than the one enclosing the largest volume dropped (one lumen, as from a scan) --> outward
//   orientation (enclosed
//   volume > 0) --> exact distances in the narrow band (narrow_band.hpp) signed by the
//   generalised winding number (winding_number.hpp), once per run of band points along a grid
//   row between two crossings of the wall --> one winding number per connected region outside
//   the band --> exact EDT carrying the band outwards (signed_distance.hpp).
//
// The winding number decides inside and outside, so that a hole left open, a crack or a
// self-intersection does not flip the sign; the model must enclose a volume somewhere (w near 1).
// Frames and units: the model is in LPS (the caller converts the frame); `unit_mm` scales it to
// mm. The grid is axis-aligned in LPS, covers the model plus band and two voxels on every side,
// and is NEGATIVE INSIDE. The library opens no file and prints nothing.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "formats/distance_grid.hpp"
#include "formats/mesh.hpp"
#include "stages/devoxelise/devoxelise.hpp"

namespace endoproto {

struct SurfaceModelParams {
  double unit_mm = 1.0;          // millimetres per model unit (10 for cm, 1000 for m)
  double grid_spacing_mm = 0.0;  // isotropic grid spacing, > 0
  std::optional<double> band_mm; // exact band half-width; none: 3 grid voxels
  int threads = 0;               // 0: hardware concurrency
  std::string where = "model";   // names the input in error messages
};

struct SurfaceModelReport {
  std::int64_t input_vertices = 0, input_faces = 0;
  std::int64_t dropped_faces = 0;       // with a repeated corner (degenerate strip triangles)
  std::int64_t boundary_loops = 0;      // open boundaries found in the model
  std::int64_t loops_capped = 0;        // flat loops closed as caps (face label 1)
  std::int64_t loops_closed = 0;        // small holes (<= 12 edges) closed as wall (label 0)
  std::int64_t loops_left_open = 0;     // longer loops that are not flat: left open
  std::int64_t cap_groups = 0;          // the model's flat face groups taken as caps
  std::int64_t pieces_dropped = 0;      // closed connected pieces but the largest in volume
  bool reoriented = false;              // faces flipped to face outwards
  MeshMeasures mesh;                    // of the output mesh
  ImageGeometry grid;
  double band_mm = 0.0;
  int threads = 1;
  BandStats band;                       // band.sign_disagreements: pseudo-normal vs winding
  std::int64_t winding_evaluations = 0; // in the band: one per run of points along a row
  double band_winding_min = 0.0, band_winding_max = 0.0;
  std::int64_t ambiguous_runs = 0;      // band runs with 0.25 < w < 0.75
  std::int64_t outer_regions = 0;       // connected regions outside the band
  std::int64_t inside_regions = 0;      // of which inside
  double grid_min_mm = 0.0, grid_max_mm = 0.0;
  std::vector<StepTime> timings;
};

struct SurfaceModelResult {
  SurfaceMesh mesh;   // closed where the model could be closed, outward; face_labels 1 on caps
  DistanceGrid grid;  // signed distance, mm, negative inside
  SurfaceModelReport report;
};

// Throws FormatError(params.where, field, ...): an empty model ("faces"), a bad spacing or band
// ("grid-spacing", "band"), a grid beyond the voxel limit ("grid-spacing"), a model that encloses
// no volume ("winding number": nowhere near 1 in the band, e.g. an open sheet).
SurfaceModelResult surface_model_distance(SurfaceMesh model, const SurfaceModelParams& params,
                                          const ProgressFn& progress = {});

// The model's boundary loops closed by fans from their centroids, labelled 1 (caps) where the
// loop is flat (its points within 10 % of its mean radius from their best-fit plane) and has at
// least 6 edges (fewer: a hole or crack in the wall), else 0 when it has at most 12 edges; a
// longer loop that is not flat is left open (the winding number copes with it);
// and, when the model carries face groups, its flat groups (all but the largest) labelled caps.
// Returns the counts into `report`. Exposed for tests.
void close_model(SurfaceMesh& mesh, SurfaceModelReport& report);

}  // namespace endoproto
