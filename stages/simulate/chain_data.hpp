// ChainData: the mutable workspace of one simulation of a ChainModel (MuJoCo's mjData role).
// Sized once from the model; the dynamics functions below never allocate.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "stages/simulate/chain_model.hpp"

namespace endoproto::sim {

struct ChainData {
  explicit ChainData(const ChainModel& model);

  // Per body (N + 1), body frame unless said otherwise.
  std::vector<Transform> X_parent;  // parent (base for body 0) -> body, at the current q
  std::vector<Mat3> world_R;        // body -> world rotation
  std::vector<Vec3> world_p;        // body origin in world, m
  std::vector<Vec6> v;              // spatial velocity
  std::vector<Vec6> c;              // velocity-product acceleration v x S qd
  std::vector<Vec6> a;              // spatial acceleration (with the gravity offset of ABA/RNEA)
  std::vector<Vec6> f;              // RNEA body forces
  std::vector<Mat6> IA;             // articulated inertia (bodies >= 1: projected past their joint, Ia, once a pass is done)
  std::vector<Vec6> pA;             // articulated bias force
  std::vector<Vec6> U;
  std::vector<double> D, u;
  std::vector<Vec6> f_ext;          // external spatial force on each body (body frame), input
  std::vector<Mat6> Ic;             // composite inertia (CRBA)
  // Linearisation of f_ext for the implicit integrator, filled by the force models (contact,
  // self-collision) when linearise_ext is set: a body displacement dx and velocity change dv
  // (spatial motion vectors, body frame) change its f_ext by -K_ext dx - D_ext dv. Symmetric
  // positive semi-definite; each force model adds its terms as if the other bodies stood still.
  std::vector<Mat6> K_ext, D_ext;
  std::vector<char> ext_linearised;  // N + 1: set by a force model that added to K_ext or D_ext
  bool linearise_ext = false;

  Eigen::VectorXd qdd;  // output of forward dynamics
  Eigen::VectorXd tau;  // output of inverse dynamics; joint 0's actuation force under ABA with
                        // prescribed insertion
  Eigen::MatrixXd M;    // joint-space mass matrix (CRBA)
};

// Index of the nonzero entry of joint b's motion subspace S_b (a unit spatial axis):
// 0 or 1 for pin joints about x or y, 5 (linear z) for the prismatic carriage.
inline int joint_axis_index(const ChainModel& model, int b) {
  if (b == 0) return 5;
  return model.axis[b] == JointAxis::X ? 0 : 1;
}

}  // namespace endoproto::sim
