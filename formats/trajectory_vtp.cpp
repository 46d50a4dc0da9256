#include "formats/trajectory_vtp.hpp"

#include <cmath>
#include <string>

#include "formats/error.hpp"
#include "formats/vtk/polydata.hpp"

namespace endoproto {

void write_trajectory_vtp(const std::filesystem::path& path, const ChainTrajectory& t,
                          const std::vector<Eigen::Vector3d>& joint_points_mm) {
  const std::string where = path.string();
  validate_trajectory(t, where);
  const std::size_t n = t.samples(), N = static_cast<std::size_t>(t.links), per = N + 1;
  if (joint_points_mm.size() != n * per)
    fail(where, "points", "expected " + std::to_string(n * per) + " joint points (samples x (links + 1)), got " +
                              std::to_string(joint_points_mm.size()));
  for (std::size_t i = 0; i < joint_points_mm.size(); ++i)
    if (!joint_points_mm[i].allFinite()) fail(where, "points[" + std::to_string(i) + "]", "not finite");

  vtk::PolyData pd;
  pd.points = joint_points_mm;
  pd.lines.reserve(n * N);
  auto& pt_time = pd.point_data["time_s"];
  pt_time.values.reserve(n * per);
  auto& c_time = pd.cell_data["time_s"];
  auto& c_sample = pd.cell_data["sample"];
  auto& c_link = pd.cell_data["link"];
  auto& c_angle = pd.cell_data["joint_angle_deg"];
  auto& c_force = pd.cell_data["contact_force_N"];
  auto& c_ins = pd.cell_data["insertion_mm"];
  c_sample.type = c_link.type = "Int32";
  for (std::size_t s = 0; s < n; ++s) {
    for (std::size_t k = 0; k < per; ++k) pt_time.values.push_back(t.time_s[s]);
    for (std::size_t j = 0; j < N; ++j) {
      const auto a = static_cast<std::int64_t>(s * per + j);
      pd.lines.push_back({a, a + 1});
      c_time.values.push_back(t.time_s[s]);
      c_sample.values.push_back(static_cast<double>(s));
      c_link.values.push_back(static_cast<double>(j + 1));
      c_angle.values.push_back(t.joint_angle_deg[s * N + j]);
      c_force.values.push_back(t.contact_force_N[s * N + j]);
      c_ins.values.push_back(t.insertion_mm[s]);
    }
  }
  if (t.moving_wall()) {
    // The duct as it moved, per cell: its offset from the imaged duct and its radius scale.
    auto& c_offset = pd.cell_data["wall_offset_mm"];
    auto& c_scale = pd.cell_data["wall_radius_scale"];
    c_offset.components = 3;
    for (std::size_t s = 0; s < n; ++s)
      for (std::size_t j = 0; j < N; ++j) {
        c_offset.values.insert(c_offset.values.end(), t.wall_offset_mm.begin() + static_cast<std::ptrdiff_t>(3 * s),
                               t.wall_offset_mm.begin() + static_cast<std::ptrdiff_t>(3 * s + 3));
        c_scale.values.push_back(t.wall_radius_scale[s]);
      }
  }
  pd.field_data["links"].values = {static_cast<double>(N)};
  pd.field_data["samples"].values = {static_cast<double>(n)};
  pd.field_strings["SPACE"] = {"LPS"};
  vtk::write_vtp(path, pd);
}

}  // namespace endoproto
