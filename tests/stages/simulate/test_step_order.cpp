// The paper's Figure 4 experiment on samples/designs/fig4-15-links.json: 15 links, every joint
// ordered 10 degrees at t = 0, base held, no duct, no gravity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "formats/chain_design.hpp"
#include "stages/simulate/step_response.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {

SimulationModel fig4_model() {
  const ChainDesign d =
      read_chain_design(std::string(ENDOPROTO_SOURCE_DIR) + "/samples/designs/fig4-15-links.json");
  return model_from_design(d, "fig4-15-links.json");
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double mean(const std::vector<double>& v, size_t from, size_t to) {
  double s = 0.0;
  for (size_t i = from; i < to; ++i) s += v[i];
  return s / static_cast<double>(to - from);
}

}  // namespace

TEST(StepOrder, MetricsOfASyntheticTrajectory) {
  // Truth by construction: theta = 10 (1 - exp(-t / 0.1)) enters the 5% band at
  // t = 0.1 ln(20) = 0.2996 s and stays; no overshoot; steady error 10 exp(-t_end / 0.1).
  ChainTrajectory t;
  t.links = 1;
  for (int i = 0; i <= 2000; ++i) {
    const double time = i * 1e-3, a = 10.0 * (1.0 - std::exp(-time / 0.1)), f = 0.0;
    t.append(time, 0.0, &a, &f);
  }
  StepOrderOptions o;
  StepOrderResult r;
  step_order_metrics(t, o, r);
  EXPECT_NEAR(r.response_time_s[0], 0.1 * std::log(20.0), 1e-3);  // one sample
  EXPECT_EQ(r.overshoot_deg[0], 0.0);
  EXPECT_NEAR(r.steady_error_deg[0], 10.0 * std::exp(-1.5 / 0.1), 1e-9);
}

TEST(StepOrder, SemiImplicitAgreesWithRk4OnTheFigure4Chain) {
  // The semi-implicit step at 1e-4 s against RK4 at its stable step (stable_time_step, half
  // of its stability bound on the light head link's sheath damping, rounded down to divide the
  // 1 ms sampling), over the transient: angles within 0.05 degree.
  const SimulationModel m = fig4_model();
  StepOrderOptions o;
  o.duration_s = 1.0;
  o.integrator = Integrator::SemiImplicit;
  o.dt_s = 1e-4;
  const StepOrderResult semi = run_step_order(m, o);
  o.integrator = Integrator::RK4;
  o.dt_s = 1e-3 / std::ceil(1e-3 / stable_time_step(m, false, Integrator::RK4));
  const StepOrderResult rk4 = run_step_order(m, o);
  ASSERT_EQ(semi.trajectory.samples(), rk4.trajectory.samples());
  double worst = 0.0;
  for (size_t i = 0; i < semi.trajectory.samples(); ++i)
    for (int j = 1; j <= 15; ++j)
      worst = std::max(worst, std::abs(semi.trajectory.angle_deg(i, j) - rk4.trajectory.angle_deg(i, j)));
  EXPECT_LT(worst, 0.05);
}

TEST(StepOrder, Figure4FifteenLinksTenDegrees) {
  const SimulationModel m = fig4_model();
  ASSERT_EQ(m.chain.n_links, 15);
  StepOrderOptions o;
  o.order_deg = 10.0;
  o.duration_s = 6.0;
  o.integrator = Integrator::SemiImplicit;
  o.dt_s = 1e-4;
  const StepOrderResult r = run_step_order(m, o);
  for (int j = 0; j < 15; ++j) {
    // Every joint ends in the band and holds the order: steady error under 0.2 degree (the
    // issue's figure) over the final 0.5 s.
    ASSERT_TRUE(std::isfinite(r.response_time_s[static_cast<size_t>(j)])) << "joint " << j + 1;
    EXPECT_LT(r.steady_error_deg[static_cast<size_t>(j)], 0.2) << "joint " << j + 1;
  }
  // Measured 0.395 s for both the head and the median joint with the sample design (the paper's
  // figure, checked against the paper in Figure4ResponseTimeIsThePapers below). Tolerance 0.05 s:
  // a regression guard on the measured figure.
  EXPECT_NEAR(r.response_time_s[14], 0.395, 0.05);
  EXPECT_NEAR(median(r.response_time_s), 0.395, 0.05);
  // The base links oscillate more than the head links (the paper: "oscillations near the base,
  // due to the important inertia supported"): overshoot and RMS deviation after 0.5 s of the
  // three base joints against the three head joints.
  EXPECT_GT(mean(r.overshoot_deg, 0, 3), 3.0 * mean(r.overshoot_deg, 12, 15) + 0.5);
  EXPECT_GT(mean(r.rms_deviation_deg, 0, 3), mean(r.rms_deviation_deg, 12, 15));
}

// The paper's Figure 4 (section 2.3.3): response about 0.4 s (here +- 0.1 s, the issue's
// tolerance, response time as defined in step_response.hpp), good precision (steady error under
// 0.2 degree) and the base oscillating more than the head, with the sample design's documented
// parameters (samples/designs/fig4-15-links.json).
TEST(StepOrder, Figure4ResponseTimeIsThePapers) {
  const SimulationModel m = fig4_model();
  StepOrderOptions o;
  o.duration_s = 6.0;
  o.integrator = Integrator::SemiImplicit;
  const StepOrderResult r = run_step_order(m, o);
  EXPECT_NEAR(median(r.response_time_s), 0.4, 0.1);
  EXPECT_NEAR(r.response_time_s[14], 0.4, 0.1);
  for (int j = 0; j < 15; ++j) EXPECT_LT(r.steady_error_deg[static_cast<size_t>(j)], 0.2) << "joint " << j + 1;
  EXPECT_GT(mean(r.overshoot_deg, 0, 3), 3.0 * mean(r.overshoot_deg, 12, 15) + 0.5);
  EXPECT_GT(mean(r.rms_deviation_deg, 0, 3), mean(r.rms_deviation_deg, 12, 15));
}
