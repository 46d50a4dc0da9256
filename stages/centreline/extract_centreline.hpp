// The centreline stage: a duct's centreline tree with radii, from its signed distance grid.
//
// Input: a DistanceGrid (LPS, mm, negative inside the lumen) and optionally the devoxelised mesh
// whose cap faces (face_labels == 1) mark where the duct leaves the scan. Output: a Centreline
// (LPS, mm): branches from the source to every end, resampled at `step_mm`, with per point the
// maximum inscribed sphere radius, the arc length from the source and the unit tangent; one node
// per bifurcation; plus a report. Opens no file.
//
// Method (distance-weighted minimal paths, after TEASAR, Sato et al. 2000, and VMTK, Antiga 2003):
//  1. Lumen voxels (distance < 0), 26-connected components.
//  2. Ends: duct openings (lumen on the grid border, clustered; mesh caps), then blind tips found
//     as in TEASAR: the voxel geodesically farthest from the source that no sphere of radius
//     1.5 R + 1 voxel around the paths found so far covers, repeatedly.
//  3. One Dijkstra run from the source over the lumen with weight (h / (R + h/2))^2 (R the depth of
//     the voxel); the path to every end is read back from it, longest first, and a path joins the
//     tree where it first enters the capture zone (0.5 R + 1 voxel) of an earlier path, so a
//     bifurcation appears once (raw VMTK output repeats the trunk once per end).
//  4. Each path is smoothed, resampled and centred to sub-voxel accuracy in the plane normal to
//     its tangent (stages/centreline/centring.hpp), twice, tangents re-estimated in between.
//  5. Ends: at an opening the line is clipped or extended to the grid border, at a cap to the cap
//     plane (it runs to the true end; VMTK stops one radius short); at a blind tip it stops where
//     the inscribed sphere reaches the tip (the medial axis's end, the centre of a round cap).
//  6. A junction slides to where the child leaves the parent's centred line; leaf branches
//     shorter than max(min_branch_length_mm, 2 radii of the parent at the junction) are pruned.
//  7. Resampling at step_mm; radius = largest sphere inside the wall (centring.hpp).
// Each step is a function of its own (stages/centreline/centreline_steps.hpp, one file per step),
// called in this order by extract_centreline.
// Cost: O(N log N) in the lumen's voxel count N for the paths, O(L) in the centreline length
// for the centring; no work is proportional to the grid's size beyond one scan of it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/distance_grid.hpp"
#include "formats/mesh.hpp"
#include "stages/centreline/duct_ends.hpp"

namespace endoproto {

struct CentrelineOptions {
  // LPS mm, inside the lumen. Default: the opening with the largest radius (or, for a lumen with
  // no opening, a blind tip).
  std::optional<Eigen::Vector3d> source_mm;
  // LPS mm, inside the lumen and connected to the source. When given, the tree runs to exactly
  // these points (and no end is searched for); otherwise to every other opening and blind tip.
  std::vector<Eigen::Vector3d> targets_mm;
  double step_mm = 0.5;               // spacing of the output points
  double min_branch_length_mm = 0.0;  // see step 6 above
  int threads = 0;                    // centring, radii, path fields; 0: the hardware's count
  std::string where = "grid";         // names the grid in error messages (e.g. its file name)
};

struct CentrelineEndReport {
  EndKind kind = EndKind::Opening;
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // where the line ends (LPS mm)
  double radius_mm = 0.0;
  bool is_source = false;
  bool used = false;     // false: ignored (other component, pruned, duplicate); see note
  std::string note;
};

struct BranchStatistics {
  int start_node = -1, end_node = -1;
  std::size_t points = 0;
  double length_mm = 0.0;
  double chord_mm = 0.0;           // distance between the end points
  double tortuosity = 0.0;         // length / chord - 1, as VMTK defines it
  double radius_mean_mm = 0.0, radius_min_mm = 0.0, radius_max_mm = 0.0;
  double curvature_mean_per_mm = 0.0, curvature_max_per_mm = 0.0;  // discrete, at inner points
};

// Per-branch geometry of any centreline (also used on references).
std::vector<BranchStatistics> branch_statistics(const Centreline& c);

struct CentrelineReport {
  std::int64_t grid_voxels = 0, lumen_voxels = 0, components = 0, component_voxels = 0;
  std::vector<CentrelineEndReport> ends;  // the source first
  int pruned_branches = 0;
  std::vector<BranchStatistics> branches;
  std::vector<std::pair<std::string, double>> timings_s;  // per step, seconds
  double total_s = 0.0;
  std::vector<std::string> notes;
};

struct CentrelineResult {
  Centreline centreline;
  CentrelineReport report;
};

// Throws FormatError(options.where, field, ...) naming the point and the reason: "distance" for a
// grid with no lumen, "source" / "targets[i]" for a point outside the lumen or not connected to
// the source, "step_mm" / "min_branch_length_mm" for invalid options. Bounded in time and memory
// by the lumen's voxel count whatever the input.
CentrelineResult extract_centreline(const DistanceGrid& grid, const CentrelineOptions& options = {},
                                    const SurfaceMesh* mesh = nullptr);

}  // namespace endoproto
