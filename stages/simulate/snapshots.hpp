// PNG snapshots of a run (endoproto-simulate --frames DIR): the chain drawn inside the duct,
// projected onto the plane of the duct's two principal axes (of the chain's when there is no
// duct), links coloured by their contact force on one scale for the whole run (blue-grey: no
// contact; yellow to red: up to the run's largest link force), the wall outline as the
// centreline offset by its radius on both sides in the view plane. Drawn with OpenCV; each file
// is written atomically (temporary name, then rename) as DIR/frame_0000.png, ...
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/trajectory.hpp"

namespace endoproto::sim {

struct SnapshotOptions {
  int width_px = 960;
  int height_px = 720;
  int max_frames = 100;       // evenly spread over the samples, the last one included
  double link_radius_mm = 1.5;
};

// joint_points_mm: samples x (N + 1), as trajectory_joint_points_mm gives. `duct` may be null.
// Returns the number of frames written. Throws FormatError naming the file on a write error.
int write_snapshots(const std::filesystem::path& dir, const ChainTrajectory& t,
                    const std::vector<Eigen::Vector3d>& joint_points_mm, const Centreline* duct,
                    const SnapshotOptions& options);

}  // namespace endoproto::sim
