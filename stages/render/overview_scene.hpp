// What the overview pictures show, as tubes for stages/render/overview.hpp (LPS, mm): the
// centreline coloured by its radius, and the chain of a simulation at one sample coloured by the
// contact force on each link.
#pragma once

#include <string_view>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/chain_design.hpp"
#include "formats/mesh.hpp"
#include "formats/trajectory.hpp"
#include "stages/render/head_camera.hpp"
#include "stages/render/overview.hpp"

namespace endoproto::render {

// One segment per pair of consecutive points of every branch, drawn with the constant radius
// `display_radius_mm` (> 0; a tube of the lumen's own radius would fill the duct), its value the
// points' radius_mm (interpolated along the segment), its object the branch index. Consecutive
// coincident points are skipped. Throws FormatError(where, ...) for a display radius <= 0.
std::vector<TubeSegment> centreline_tubes(const Centreline& centreline, double display_radius_mm,
                                          std::string_view where = "centreline");

// The display radius chosen when none is given: a fifth of the median point radius, at least
// 1.5 pixels of `mm_per_pixel` so the tubes stay visible on a small picture.
double default_centreline_tube_radius(const Centreline& centreline, double mm_per_pixel);

// Smallest and largest point radius (mm) over every branch; {0, 0} without points.
std::pair<double, double> radius_range(const Centreline& centreline);

// The chain at trajectory sample `sample`: one segment per link (object = link number 1..N), from
// its proximal joint to its distal face (link_poses), with the design's outer radius, its value
// the link's total normal contact force (N). Throws FormatError(where, ...) for a sample out of
// range or a trajectory whose link count differs from the design's.
std::vector<TubeSegment> chain_tubes(const ChainTrajectory& trajectory, const ChainDesign& design,
                                     const DuctEntryPose& entry, std::size_t sample,
                                     std::string_view where = "trajectory");

// The sample whose time is nearest to time_s (the earlier one on a tie; the last sample for a time
// after the end, as a run stopped early by its target shows its final state). Throws FormatError
// for an empty trajectory or a time before the first sample's (by more than 1e-9 s).
std::size_t nearest_sample(const ChainTrajectory& trajectory, double time_s, std::string_view where = "trajectory");

// The largest per-link contact force over every sample (N), 0 for a force-free run.
double max_contact_force(const ChainTrajectory& trajectory);

// Bounding box of a mesh's vertices and of the tubes (ends widened by their radii), LPS mm.
Eigen::AlignedBox3d scene_box(const SurfaceMesh& mesh, const std::vector<TubeSegment>& tubes);

}  // namespace endoproto::render
