// World geometry of a sampled chain trajectory, for the .vtp time series and the snapshots: the
// joints' positions from the recorded insertion and joint angles through the model's forward
// kinematics (the model placed as in the run).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "formats/trajectory.hpp"
#include "stages/simulate/model_from_design.hpp"

namespace endoproto::sim {

// Per sample, N + 1 points in LPS mm: joints 1..N (each link's proximal end), then the head's
// tip. Sample-major, the layout write_trajectory_vtp takes.
std::vector<Eigen::Vector3d> trajectory_joint_points_mm(const SimulationModel& model, const ChainTrajectory& t);

}  // namespace endoproto::sim
