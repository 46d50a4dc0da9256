// Camera paths for a flight through the duct along its centreline (LPS, mm).
//
// The camera leaves the centreline's source and follows the path to the far end of one branch,
// one frame every step_mm of arc length. It looks along the path's tangent smoothed over
// +-smoothing_mm (the chord between the points smoothing_mm behind and ahead, which removes the
// voxel-scale wiggle of an extracted centreline). Its up vector is carried along by parallel
// transport (the rotation-minimising frame, double reflection of Wang et al., "Computation of
// rotation minimizing frames", ACM TOG 27(1), 2008), so the picture never spins or flips where
// the duct turns through the vertical, as a fixed world up would make it.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string_view>
#include <vector>

#include "formats/centreline.hpp"
#include "stages/render/camera.hpp"

namespace endoproto::render {

struct FlythroughOptions {
  int branch = 0;              // the branch whose far end the flight reaches
  double step_mm = 0.5;        // > 0: arc length between frames
  double smoothing_mm = 3.0;   // >= 0: half-width of the tangent's chord
  double fov_deg = 90.0;
  // Up of the first frame (its part orthogonal to the first forward). Unset: anterior (-y in
  // LPS), the usual "up" of a supine patient's images, or superior (+z) when the path starts
  // along the antero-posterior axis.
  std::optional<Eigen::Vector3d> initial_up;
};

// The polyline from the source to the far end of `branch`: the branch itself, preceded by the
// branches leading to its start node from the source (a branch starting on the middle of another
// is preceded by that branch's part up to the junction). Consecutive duplicate points are
// dropped. Throws FormatError(where, "branch", ...) for an index out of range.
std::vector<Eigen::Vector3d> source_to_branch_end(const Centreline& c, int branch,
                                                  std::string_view where = "centreline");

// The frames of the flight: positions at arc 0, step_mm, 2 step_mm, ... up to the path's length
// (the last frame at the far end). Throws FormatError(where, field, ...) for invalid options, a
// path of zero length, or more than max_frames frames.
std::vector<Camera> flythrough_cameras(const Centreline& c, const FlythroughOptions& options,
                                       std::string_view where = "centreline",
                                       std::size_t max_frames = 1000000);

// Parallel transport of `up0` along the frames whose positions and unit forwards are given:
// returns one unit up per frame, orthogonal to its forward.
std::vector<Eigen::Vector3d> transport_up(const std::vector<Eigen::Vector3d>& positions,
                                          const std::vector<Eigen::Vector3d>& forwards,
                                          const Eigen::Vector3d& up0);

}  // namespace endoproto::render
