#include "stages/simulate/trajectory_geometry.hpp"

#include <numbers>

#include "stages/simulate/chain_data.hpp"
#include "stages/simulate/dynamics.hpp"

namespace endoproto::sim {

std::vector<Eigen::Vector3d> trajectory_joint_points_mm(const SimulationModel& model, const ChainTrajectory& t) {
  const ChainModel& m = model.chain;
  const int N = m.n_links;
  ChainData d(m);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(m.dofs()), qd = Eigen::VectorXd::Zero(m.dofs());
  std::vector<Eigen::Vector3d> out;
  out.reserve(t.samples() * static_cast<std::size_t>(N + 1));
  const double deg = std::numbers::pi / 180.0;
  for (std::size_t s = 0; s < t.samples(); ++s) {
    q[0] = t.insertion_mm[s] * 1e-3;
    for (int j = 1; j <= N; ++j) q[j] = t.angle_deg(s, j) * deg;
    forward_kinematics(m, d, q, qd);
    for (int b = 1; b <= N; ++b) out.push_back(d.world_p[b] * 1e3);
    out.push_back((d.world_p[N] + d.world_R[N] * Vec3(0.0, 0.0, m.length_m[N])) * 1e3);
  }
  return out;
}

}  // namespace endoproto::sim
