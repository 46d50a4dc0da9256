#include "stages/simulate/chain_data.hpp"

namespace endoproto::sim {

ChainData::ChainData(const ChainModel& model) {
  const size_t nb = static_cast<size_t>(model.dofs());
  X_parent.resize(nb);
  world_R.assign(nb, Mat3::Identity());
  world_p.assign(nb, Vec3::Zero());
  v.assign(nb, Vec6::Zero());
  c.assign(nb, Vec6::Zero());
  a.assign(nb, Vec6::Zero());
  f.assign(nb, Vec6::Zero());
  IA.assign(nb, Mat6::Zero());
  pA.assign(nb, Vec6::Zero());
  U.assign(nb, Vec6::Zero());
  D.assign(nb, 0.0);
  u.assign(nb, 0.0);
  f_ext.assign(nb, Vec6::Zero());
  Ic.assign(nb, Mat6::Zero());
  K_ext.assign(nb, Mat6::Zero());
  D_ext.assign(nb, Mat6::Zero());
  ext_linearised.assign(nb, 0);
  qdd = Eigen::VectorXd::Zero(model.dofs());
  tau = Eigen::VectorXd::Zero(model.dofs());
  M = Eigen::MatrixXd::Zero(model.dofs(), model.dofs());
}

}  // namespace endoproto::sim
