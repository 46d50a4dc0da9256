#include "stages/simulate/step_response.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace endoproto::sim {

void step_order_metrics(const ChainTrajectory& t, const StepOrderOptions& o, StepOrderResult& r) {
  const int N = t.links;
  const std::size_t n = t.samples();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.response_time_s.assign(static_cast<size_t>(N), nan);
  r.steady_error_deg.assign(static_cast<size_t>(N), nan);
  r.overshoot_deg.assign(static_cast<size_t>(N), 0.0);
  r.rms_deviation_deg.assign(static_cast<size_t>(N), nan);
  if (n == 0) return;
  const double t_end = t.time_s[n - 1];
  const double band = o.band * std::abs(o.order_deg);
  for (int j = 1; j <= N; ++j) {
    const size_t J = static_cast<size_t>(j - 1);
    double last_out = -1.0;
    bool out_at_end = false;
    double steady = 0.0, sum2 = 0.0;
    int count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double e = t.angle_deg(i, j) - o.order_deg;
      const bool out = std::abs(e) > band;
      if (out) last_out = static_cast<double>(i);
      out_at_end = out;
      r.overshoot_deg[J] = std::max(r.overshoot_deg[J], std::copysign(1.0, o.order_deg) * e);
      if (t.time_s[i] >= t_end - o.steady_window_s) steady = std::max(steady, std::abs(e));
      if (t.time_s[i] >= o.oscillation_from_s) { sum2 += e * e; ++count; }
    }
    if (!out_at_end)
      r.response_time_s[J] = last_out < 0.0 ? t.time_s[0] : t.time_s[static_cast<size_t>(last_out) + 1];
    r.steady_error_deg[J] = steady;
    if (count) r.rms_deviation_deg[J] = std::sqrt(sum2 / count);
  }
}

StepOrderResult run_step_order(const SimulationModel& model, const StepOrderOptions& o) {
  SimulationOptions so;
  so.integrator = o.integrator;
  so.dt_s = o.dt_s;
  so.base = BaseDrive::Held;
  Simulation sim(model, so);
  const int N = model.chain.n_links;
  Eigen::VectorXd orders = Eigen::VectorXd::Constant(N + 1, o.order_deg * std::numbers::pi / 180.0);
  orders[0] = 0.0;
  sim.set_joint_orders(orders);

  StepOrderResult r;
  r.trajectory.links = N;
  std::vector<double> angles(static_cast<size_t>(N)), forces(static_cast<size_t>(N), 0.0);
  const long total = std::lround(o.duration_s / o.dt_s);
  const long every = std::max(1L, std::lround(o.sample_period_s / o.dt_s));
  auto sample = [&] {
    for (int j = 1; j <= N; ++j) angles[static_cast<size_t>(j - 1)] = sim.q()[j] * 180.0 / std::numbers::pi;
    r.trajectory.append(sim.time_s(), sim.q()[0] * 1e3, angles.data(), forces.data());
  };
  sample();
  for (long k = 1; k <= total; ++k) {
    sim.step();
    if (k % every == 0 || k == total) sample();
  }
  r.sma_energy_J = sim.sma_energy_J();
  r.steps = sim.steps();
  r.simulated_time_s = sim.time_s();
  step_order_metrics(r.trajectory, o, r);
  return r;
}

}  // namespace endoproto::sim
