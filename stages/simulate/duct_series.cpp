#include "stages/simulate/duct_series.hpp"

#include <cstdio>

#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/pvd_collection.hpp"
#include "formats/trajectory_vtp.hpp"
#include "stages/render/moving_duct.hpp"

namespace endoproto::sim {

namespace {

std::string numbered(const char* stem, std::size_t sample) {
  char name[48];
  std::snprintf(name, sizeof name, "%s_%05zu.vtp", stem, sample);
  return name;
}

// Sample i alone, with its joints' points.
ChainTrajectory one_sample(const ChainTrajectory& t, std::size_t i) {
  ChainTrajectory s;
  s.links = t.links;
  const std::size_t n = static_cast<std::size_t>(t.links);
  s.append(t.time_s[i], t.insertion_mm[i], &t.joint_angle_deg[i * n], &t.contact_force_N[i * n]);
  s.append_wall(&t.wall_offset_mm[3 * i], t.wall_radius_scale[i]);
  return s;
}

}  // namespace

std::filesystem::path duct_series_path(const std::filesystem::path& trajectory_vtp) {
  std::filesystem::path p = trajectory_vtp;
  return p.replace_extension(".pvd");
}

void write_duct_series(const std::filesystem::path& trajectory_vtp, const ChainTrajectory& t,
                       const std::vector<Eigen::Vector3d>& joint_points_mm, const SurfaceMesh& imaged,
                       const Centreline& centreline, const DuctMotion& motion) {
  const std::filesystem::path pvd = duct_series_path(trajectory_vtp);
  if (!t.moving_wall() || t.samples() == 0) fail(pvd.string(), "trajectory", "no moving wall to write");
  const std::string folder_name = trajectory_vtp.stem().string() + "-series";
  const std::filesystem::path folder = trajectory_vtp.parent_path() / folder_name;
  const render::DuctDeformation deformation(imaged, centreline, &motion);
  const std::size_t n = t.samples(), stride = (n + kMaxSeriesSteps - 1) / kMaxSeriesSteps;
  const std::size_t points = static_cast<std::size_t>(t.links) + 1;
  std::vector<std::size_t> samples;
  for (std::size_t i = 0; i < n; i += stride) samples.push_back(i);
  if (samples.back() != n - 1) samples.push_back(n - 1);
  std::vector<PvdDataSet> datasets;
  try {
    std::filesystem::create_directories(folder);
    for (const std::size_t i : samples) {
      const render::WallPose pose = render::wall_pose(t, i);
      const std::string duct = numbered("duct", i), chain = numbered("chain", i);
      write_mesh(folder / duct, render::moved_mesh(imaged, deformation, pose));
      const std::vector<Eigen::Vector3d> joints(joint_points_mm.begin() + static_cast<std::ptrdiff_t>(i * points),
                                                joint_points_mm.begin() + static_cast<std::ptrdiff_t>((i + 1) * points));
      write_trajectory_vtp(folder / chain, one_sample(t, i), joints);
      datasets.push_back({t.time_s[i], 0, folder_name + "/" + duct});
      datasets.push_back({t.time_s[i], 1, folder_name + "/" + chain});
    }
    write_pvd_collection(pvd, datasets);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove_all(folder, ec);
    std::filesystem::remove(pvd, ec);
    throw;
  }
}

}  // namespace endoproto::sim
