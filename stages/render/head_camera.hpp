// The camera on the head of a simulated chain: its pose from the joint angles and insertion of a
// ChainTrajectory (formats/trajectory.hpp), the link lengths and joint axes of the ChainDesign
// that produced it, and the duct entry that placed the chain (LPS, mm).
//
// The kinematics are the simulator's (stages/simulate/chain_model.hpp, duct_run.hpp):
//   base frame  z along the entry tangent; x the unit part of world x orthogonal to z (world y
//               when |tangent.x| >= 0.9); y = z cross x; origin at source - (sum of lengths) z,
//               so that the straight chain, not inserted, ends at the source
//   carriage    translated by the insertion along base z
//   link j      origin on joint j at the distal end of link j - 1 (of the carriage for j = 1),
//               rotated by theta_j about the previous frame's x or y axis (the design's pattern)
// The camera sits at the head's distal end, the centre of link N's far face, looking along link
// N's z axis, its up link N's y axis (the base y is anterior for an entry running inferiorly).
#pragma once

#include <Eigen/Core>
#include <string_view>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/chain_design.hpp"
#include "formats/trajectory.hpp"
#include "stages/render/camera.hpp"

namespace endoproto::render {

struct DuctEntryPose {
  Eigen::Vector3d source_mm = Eigen::Vector3d::Zero();  // LPS
  Eigen::Vector3d tangent = Eigen::Vector3d::UnitZ();   // unit, into the duct
};

// The first point of the first branch leaving the source and the duct's axis there
// (branch_start_axis), as the simulator takes them. Throws FormatError(where, field, ...) when
// there is no source or no defined axis.
DuctEntryPose duct_entry_pose(const Centreline& c, std::string_view where = "centreline");

// Pose of link N's distal end in LPS mm: position, and the rotation whose columns are the
// head's x, y, z axes. `angles_deg` holds theta_1..theta_N.
struct HeadPose {
  Eigen::Vector3d tip_mm;
  Eigen::Matrix3d axes;
};
HeadPose head_pose(const ChainDesign& design, const DuctEntryPose& entry, double insertion_mm,
                   const double* angles_deg);

// Every link's pose in LPS mm, base (link 1) first: its axis from the joint at its proximal end
// to the centre of its distal face, and the rotation whose columns are its x, y, z axes. The last
// link's distal end and axes are head_pose's.
struct LinkPose {
  Eigen::Vector3d proximal_mm;
  Eigen::Vector3d distal_mm;
  Eigen::Matrix3d axes;
};
std::vector<LinkPose> link_poses(const ChainDesign& design, const DuctEntryPose& entry, double insertion_mm,
                                 const double* angles_deg);

// One camera per `every`-th sample of the trajectory (the first always, then samples every,
// 2 every, ...). Throws FormatError(where, field, ...) when the trajectory fails
// validate_trajectory, its link count differs from the design's, or every < 1.
std::vector<Camera> head_cameras(const ChainTrajectory& trajectory, const ChainDesign& design,
                                 const DuctEntryPose& entry, double fov_deg, int every = 1,
                                 std::string_view where = "trajectory");

}  // namespace endoproto::render
