// ChainTrajectory with the chain's geometry as one VTK XML PolyData file (.vtp) that ParaView
// opens as it is: every sample of the run in one polydata, told apart by a time field.
//
// Why one file with a time field, not one file per sample and a .pvd collection: a run writes
// thousands of samples, one atomic write keeps a failed run from leaving a half-written series,
// and in ParaView the whole sweep shows at once (colour by time_s or contact_force_N) while a
// Threshold on time_s (or on sample) isolates one instant. Layout:
//   points      per sample, N + 1 points (LPS mm, the project frame): the origins of joints 1..N
//               (each link's proximal end) then the head's tip; sample-major
//   lines       per sample, N two-point cells: link j from point j-1 to point j of the sample
//   point data  time_s
//   cell data   time_s, sample (0-based), link (1..N), joint_angle_deg (joint j of link j),
//               contact_force_N (total normal contact force on the link), insertion_mm; for a
//               moving duct also wall_offset_mm (3 components: the duct's displacement from the
//               imaged one, LPS mm) and wall_radius_scale (its lumen's radius R (1 + s))
//   field data  links (N), samples; string array SPACE = "LPS"
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "formats/trajectory.hpp"

namespace endoproto {

// joint_points_mm: samples x (N + 1) points as above. Validates the trajectory and the point
// count (FormatError naming the file and field), then writes atomically (temporary, rename).
void write_trajectory_vtp(const std::filesystem::path& path, const ChainTrajectory& t,
                          const std::vector<Eigen::Vector3d>& joint_points_mm);

}  // namespace endoproto
