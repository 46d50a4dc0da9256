// The divergence guard: every cause stops the run with a SimulationError naming the time, the
// link and the cause (the wall penetration and non-finite cases are in test_simulator.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "stages/simulate/simulator.hpp"

using namespace endoproto;
using namespace endoproto::sim;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

TEST(Divergence, EnergyBlowUpNamesTheFastestLink) {
  ChainDesign d;
  d.links.lengths_mm.assign(3, 10.0);
  const SimulationModel m = model_from_design(d);
  SimulationOptions o;
  o.max_speed_m_s = 10.0;
  Simulation sim(m, o);
  for (int k = 0; k < 10; ++k) sim.step();  // a quiet start: no error
  // Joint 2 spinning at 5000 rad/s: link 3's centre moves at 75 m/s, far beyond the bound of
  // the whole chain at 10 m/s; link 3 carries the most kinetic energy.
  Eigen::VectorXd q = Eigen::VectorXd::Zero(4), qd = Eigen::VectorXd::Zero(4);
  qd[2] = 5000.0;
  sim.set_state(q, qd);
  const double t = sim.time_s();
  try {
    sim.step();
    FAIL() << "no divergence";
  } catch (const SimulationError& e) {
    const std::string what = e.what();
    EXPECT_TRUE(contains(what, "kinetic energy")) << what;
    EXPECT_TRUE(contains(what, "link 3")) << what;
    EXPECT_EQ(e.link(), 3);
    EXPECT_NEAR(e.time_s(), t, 1e-12);
    char stamp[32];
    std::snprintf(stamp, sizeof stamp, "t = %.6f s", t);
    EXPECT_TRUE(contains(what, stamp)) << what;
  }
}

TEST(Divergence, LinksOverlappingDeeperThanTheRadiusStop) {
  // A planar chain of twelve 6 mm links set curled at 40 degrees per joint: the polygon closes
  // after nine links: link 9 ends on link 1's joint and link 10 lies on link 1 (overlap
  // 2 r = 3 mm > r).
  ChainDesign d;
  d.links.lengths_mm.assign(12, 6.0);
  d.joints.axis_pattern = AxisPattern::Explicit;
  d.joints.axes.assign(12, endoproto::JointAxis::X);
  d.joints.limit_deg = 45.0;
  const SimulationModel m = model_from_design(d);
  Simulation sim(m, SimulationOptions{});
  Eigen::VectorXd q = Eigen::VectorXd::Constant(13, 40.0 * kDeg), qd = Eigen::VectorXd::Zero(13);
  q[0] = 0.0;
  sim.set_state(q, qd);
  try {
    sim.step();
    FAIL() << "no divergence";
  } catch (const SimulationError& e) {
    const std::string what = e.what();
    EXPECT_TRUE(contains(what, "overlap")) << what;
    EXPECT_TRUE(contains(what, "link radius")) << what;
    EXPECT_TRUE(contains(what, "t = 0.000000 s")) << what;
    EXPECT_GE(e.link(), 9);  // links 9 and 10 both lie on link 1
    EXPECT_LE(e.link(), 12);
  }
  // The same pose with link-versus-link collision off is a legal, if unphysical, state.
  SimulationModel off = m;
  off.self_collision.enabled = false;
  Simulation free_sim(off, SimulationOptions{});
  free_sim.set_state(q, qd);
  EXPECT_NO_THROW(free_sim.step());
}
