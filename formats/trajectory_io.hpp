// ChainTrajectory as CSV: a comment line "# endoproto-chain-trajectory v1", then the header
//   time_s,insertion_mm,theta_1_deg,...,theta_N_deg,force_1_N,...,force_N_N
// and one row per sample, numbers written with 17 significant digits (exact round trip). A
// moving duct's trajectory adds four columns at the end of each row,
//   wall_dx_mm,wall_dy_mm,wall_dz_mm,wall_radius_scale
// (ChainTrajectory::wall_offset_mm and wall_radius_scale); a still duct's has none.
#pragma once

#include <filesystem>

#include "formats/limits.hpp"
#include "formats/trajectory.hpp"

namespace endoproto {

// Validates, then writes atomically (temporary name, then rename).
void write_trajectory_csv(const std::filesystem::path& path, const ChainTrajectory& t);

// Reads and validates. Errors name the file and the field: "traj.csv: row 12, theta_3_deg:
// expected a number". The file size is bounded by limits.max_bytes and the value count
// (rows x columns) by limits.max_elements.
ChainTrajectory read_trajectory_csv(const std::filesystem::path& path,
                                    const ReadLimits& limits = default_limits());

}  // namespace endoproto
