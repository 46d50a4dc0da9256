#include "formats/trajectory.hpp"

#include <cmath>
#include <string>

#include "formats/error.hpp"

namespace endoproto {

void ChainTrajectory::append(double t_s, double insertion, const double* angles_deg,
                             const double* forces_N) {
  time_s.push_back(t_s);
  insertion_mm.push_back(insertion);
  joint_angle_deg.insert(joint_angle_deg.end(), angles_deg, angles_deg + links);
  contact_force_N.insert(contact_force_N.end(), forces_N, forces_N + links);
}

void ChainTrajectory::append_wall(const double* offset_mm, double radius_scale) {
  wall_offset_mm.insert(wall_offset_mm.end(), offset_mm, offset_mm + 3);
  wall_radius_scale.push_back(radius_scale);
}

void validate_trajectory(const ChainTrajectory& t, std::string_view where) {
  if (t.links < 1) fail(where, "links", "must be at least 1 (got " + std::to_string(t.links) + ")");
  const std::size_t n = t.time_s.size(), N = static_cast<std::size_t>(t.links);
  auto size_check = [&](const char* field, std::size_t got, std::size_t want) {
    if (got != want)
      fail(where, field, "expected " + std::to_string(want) + " values, got " + std::to_string(got));
  };
  size_check("insertion_mm", t.insertion_mm.size(), n);
  size_check("joint_angle_deg", t.joint_angle_deg.size(), n * N);
  size_check("contact_force_N", t.contact_force_N.size(), n * N);
  if (t.moving_wall()) {
    size_check("wall_offset_mm", t.wall_offset_mm.size(), 3 * n);
    size_check("wall_radius_scale", t.wall_radius_scale.size(), n);
    for (std::size_t i = 0; i < 3 * n; ++i)
      if (!std::isfinite(t.wall_offset_mm[i])) fail(where, "wall_offset_mm[" + std::to_string(i / 3) + "]", "not finite");
    for (std::size_t i = 0; i < n; ++i)
      if (!(std::isfinite(t.wall_radius_scale[i]) && t.wall_radius_scale[i] > -1.0))
        fail(where, "wall_radius_scale[" + std::to_string(i) + "]", "must be finite and above -1");
  }
  for (std::size_t i = 0; i < n; ++i) {
    // Appended piecewise: g++ 12 warns falsely (-Wrestrict) on "[" + std::to_string(i).
    std::string at("[");
    at += std::to_string(i);
    at += ']';
    if (!std::isfinite(t.time_s[i])) fail(where, "time_s" + at, "not finite");
    if (i > 0 && t.time_s[i] < t.time_s[i - 1]) fail(where, "time_s" + at, "decreases");
    if (!std::isfinite(t.insertion_mm[i])) fail(where, "insertion_mm" + at, "not finite");
    for (std::size_t j = 0; j < N; ++j) {
      const std::size_t k = i * N + j;
      std::string aj = at;
      aj += '[';
      aj += std::to_string(j + 1);
      aj += ']';
      if (!std::isfinite(t.joint_angle_deg[k])) fail(where, "joint_angle_deg" + aj, "not finite");
      if (!std::isfinite(t.contact_force_N[k])) fail(where, "contact_force_N" + aj, "not finite");
      if (t.contact_force_N[k] < 0.0) fail(where, "contact_force_N" + aj, "negative");
    }
  }
}

}  // namespace endoproto
