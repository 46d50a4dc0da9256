// The ParaView time series of a run in a moving duct (formats/pvd_collection.hpp): beside the
// trajectory OUT.vtp, OUT.pvd and the folder OUT-series/ holding, at every written sample, the
// duct's wall mesh where it stood (duct_NNNNN.vtp, part 0: stages/render/moving_duct.hpp moves
// the imaged mesh by the sample's wall offset and pulsation, or onto a grid sequence's blend) and
// the chain at that sample (chain_NNNNN.vtp, part 1, as the trajectory .vtp lays out one sample).
// ParaView plays the .pvd: the duct and the chain move together.
//
// Why a series of meshes, not the mesh once with a displacement array per time: ParaView plays a
// .pvd as it is, while per-time arrays need a filter chain per step; and a pulsation's or a
// sequence's wall is not one displacement field scaled in time.
// At most kMaxSeriesSteps samples are written, evenly (every k-th and the last), so that a long
// run at 100 samples/s does not write thousands of meshes.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/duct_motion.hpp"
#include "formats/mesh.hpp"
#include "formats/trajectory.hpp"

namespace endoproto::sim {

inline constexpr std::size_t kMaxSeriesSteps = 100;

// The .pvd's path for a trajectory OUT.vtp: OUT.pvd (the series' folder OUT-series/).
std::filesystem::path duct_series_path(const std::filesystem::path& trajectory_vtp);

// Writes the folder's files, then the .pvd last; on a failure removes what it wrote. The
// trajectory must carry its wall columns; joint_points_mm as trajectory_joint_points_mm gives.
void write_duct_series(const std::filesystem::path& trajectory_vtp, const ChainTrajectory& t,
                       const std::vector<Eigen::Vector3d>& joint_points_mm, const SurfaceMesh& imaged,
                       const Centreline& centreline, const DuctMotion& motion);

}  // namespace endoproto::sim
