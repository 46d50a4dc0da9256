#include "stages/simulate/agents.hpp"

#include <algorithm>
#include <cmath>

namespace endoproto::sim {

namespace {

int type_of(JointAxis a) { return a == JointAxis::X ? 0 : 1; }

Vec3 unit_axis(int type) { return type == 0 ? Vec3::UnitX() : Vec3::UnitY(); }

// Rotation of joint j's child frame relative to its parent: R(theta) about x or y.
Mat3 joint_rotation(JointAxis a, double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  Mat3 R;
  if (a == JointAxis::X) R << 1, 0, 0, 0, c, -s, 0, s, c;
  else R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

}  // namespace

AgentsController::AgentsController(const SimulationModel& model)
    : model_(&model), n_(model.chain.n_links) {
  const size_t size = static_cast<size_t>(2 * (n_ + 1));
  m_.assign(size, 0.0);
  p_.assign(size, 0);
  nx_.assign(size, 0);
  const int K = std::max(2, model.agents.links_per_agent);
  for (int i = 1; i <= n_; ++i) {
    const int first = std::max(1, i - K / 2 + 1), last = std::min(n_, i + K / 2);
    for (int t = 0; t < 2; ++t) {
      int p = 0, nx = 0;
      for (int j = first; j <= i; ++j)
        if (type_of(model.chain.axis[j]) == t) p = j;
      for (int j = last; j > i; --j)
        if (type_of(model.chain.axis[j]) == t) nx = j;
      p_[static_cast<size_t>(2 * i + t)] = p;
      nx_[static_cast<size_t>(2 * i + t)] = p ? nx : 0;
    }
  }
}

void AgentsController::reset() { std::fill(m_.begin(), m_.end(), 0.0); }

void AgentsController::update(const std::vector<Vec3>& sensed, const Eigen::Ref<const Eigen::VectorXd>& q,
                              double period_s, Eigen::VectorXd& orders, std::vector<char>& engaged) {
  const ChainModel& c = model_->chain;
  const AgentParams& ap = model_->agents;
  const double rate = ap.integration_time_s > 0 ? ap.gain_rad_per_N / ap.integration_time_s : 0.0;
  const double relax = ap.relax_time_s > 0 ? std::exp(-period_s / ap.relax_time_s) : 0.0;
  for (int i = 1; i <= n_; ++i) {
    const Vec3& F = sensed[static_cast<size_t>(i)];
    const double f = F.norm();
    double* m = &m_[static_cast<size_t>(2 * i)];
    if (!(f > ap.threshold_N)) {
      for (int t = 0; t < 2; ++t) {
        m[t] *= relax;
        if (std::abs(m[t]) < release_rad) m[t] = 0.0;
      }
      continue;
    }
    const double excess = (f - ap.threshold_N) / f;
    // The sensing point in link i's frame, and the geometry of the two joints that precede it.
    const Vec3 centre(0, 0, 0.5 * c.length_m[i]);
    for (int t = 0; t < 2; ++t) {
      const int p = p_[static_cast<size_t>(2 * i + t)];
      if (p == 0) continue;
      Vec3 u;
      if (p == i) {
        u = unit_axis(t).cross(centre);
      } else {
        // Joint i - 1 (the other axis type): its axis and origin seen from link i, through
        // joint i's rotation, the only angle the agent needs.
        const Mat3 Rt = joint_rotation(c.axis[i], q[i]).transpose();
        const Vec3 axis = Rt * unit_axis(t);
        const Vec3 origin = Rt * Vec3(0, 0, -c.length_m[i - 1]);
        u = axis.cross(centre - origin);
      }
      const double un = u.norm();
      if (!(un > 0)) continue;
      const double Ft = F.dot(u) / un;
      // An order beyond the stop is never carried out: bounded there, it cannot wind up.
      const double lim = model_->joints[p].limit_rad;
      m[t] = std::clamp(m[t] - rate * excess * Ft * period_s, -lim, lim);
    }
  }
  for (int j = 1; j <= n_; ++j) orders[j] = 0.0;
  std::fill(engaged.begin(), engaged.end(), 0);
  for (int i = 1; i <= n_; ++i)
    for (int t = 0; t < 2; ++t) {
      const double a = m_[static_cast<size_t>(2 * i + t)];
      if (a == 0.0) continue;
      if (const int p = p_[static_cast<size_t>(2 * i + t)]) {
        orders[p] += a;
        engaged[static_cast<size_t>(p)] = 1;
      }
      if (const int nx = nx_[static_cast<size_t>(2 * i + t)]) {
        orders[nx] -= a;
        engaged[static_cast<size_t>(nx)] = 1;
      }
    }
  for (int j = 1; j <= n_; ++j) {
    const double lim = model_->joints[j].limit_rad;
    orders[j] = std::clamp(orders[j], -lim, lim);
  }
}

}  // namespace endoproto::sim
