#include "stages/simulate/agents.hpp"

#include <algorithm>
#include <cmath>

namespace endoproto::sim {

namespace {

int type_of(JointAxis a) { return a == JointAxis::X ? 0 : 1; }

// Rotation of joint j's child frame relative to its parent: R(theta) about x or y.
Mat3 joint_rotation(JointAxis a, double theta) {
  return pin_rotation(a == JointAxis::X, std::cos(theta), std::sin(theta));
}

}  // namespace

AgentsController::AgentsController(const SimulationModel& model) : model_(&model), n_(model.chain.n_links) {
  const size_t size = static_cast<size_t>(n_ + 1);
  next_.assign(size, 0);
  stiffness_.assign(size, 0.0);
  moment_.assign(size, 0.0);
  hold_s_.assign(size, 0.0);
  const int K = std::max(2, model.agents.links_per_agent);
  for (int j = 1; j <= n_; ++j) {
    for (int i = j + 1; i <= std::min(n_, j + K - 1); ++i)
      if (model.chain.axis[i] == model.chain.axis[j]) {
        next_[static_cast<size_t>(j)] = i;
        break;
      }
    const SmaJointParams& s = model.sma[j];
    stiffness_[static_cast<size_t>(j)] =
        model.joints[j].stiffness_Nm_rad + 2.0 * s.lever_arm_m * s.lever_arm_m * s.spring.stiffness_N_m(1.0);
  }
}

void AgentsController::reset() {
  std::fill(moment_.begin(), moment_.end(), 0.0);
  std::fill(hold_s_.begin(), hold_s_.end(), 0.0);
}

void AgentsController::update(const std::vector<Vec3>& sensed, const Eigen::Ref<const Eigen::VectorXd>& q,
                              double period_s, Eigen::VectorXd& orders, std::vector<char>& engaged) {
  const ChainModel& c = model_->chain;
  const AgentParams& ap = model_->agents;
  // Step 1, from the head: the wrench of the contact beyond joint j, in link j's frame about
  // joint j (its origin).
  Vec3 f = Vec3::Zero(), m = Vec3::Zero();
  bool touched = false;
  for (int j = n_; j >= 1; --j) {
    const size_t J = static_cast<size_t>(j);
    if (j < n_) {
      // From link j + 1's frame (origin at joint j + 1, at z = L_j in link j) to link j's.
      const Mat3 R = joint_rotation(c.axis[j + 1], q[j + 1]);
      f = R * f;
      m = R * m + Vec3(0, 0, c.length_m[j]).cross(f);
    }
    const Vec3 push = -sensed[J];  // the wall's force on the link
    f += push;
    m += Vec3(0, 0, 0.5 * c.length_m[j]).cross(push);
    touched = touched || sensed[J].norm() > ap.threshold_N;
    moment_[J] = m[type_of(c.axis[j])];
    hold_s_[J] = touched ? ap.relax_time_s : std::max(0.0, hold_s_[J] - period_s);
  }
  // Steps 2 and 3: the yield orders, as offsets from the angles, and the opposite orders.
  for (int j = 1; j <= n_; ++j) orders[j] = 0.0;
  std::fill(engaged.begin(), engaged.end(), 0);
  for (int j = 1; j <= n_; ++j) {
    const size_t J = static_cast<size_t>(j);
    if (!(hold_s_[J] > 0.0)) continue;
    engaged[J] = 1;
    const double yield = ap.yield_gain * moment_[J] / stiffness_[J];
    orders[j] += yield;
    if (const int nx = next_[J]) {
      orders[nx] -= ap.opposite_order_fraction * yield;
      engaged[static_cast<size_t>(nx)] = 1;
    }
  }
  // Step 4.
  for (int j = 1; j <= n_; ++j) {
    const double lim = model_->joints[j].limit_rad;
    orders[j] = engaged[static_cast<size_t>(j)] ? std::clamp(q[j] + orders[j], -lim, lim) : 0.0;
  }
}

}  // namespace endoproto::sim
