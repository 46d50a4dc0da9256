// Link-versus-link collision: FCL's capsule distance against an independent closest-point
// computation, a planar chain curling onto itself that cannot pass through itself (and does when
// the switch is off), no allocation in the step with pairs in contact.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>

#include "stages/simulate/dynamics.hpp"
#include "stages/simulate/self_collision.hpp"
#include "stages/simulate/simulator.hpp"
#include "tests/support/allocation_counter.hpp"

using namespace endoproto;
using namespace endoproto::sim;

using endoproto::testing::allocation_count;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Distance between segments [a0, a1] and [b0, b1] minus both radii. The squared distance is a
// convex function of the two segment parameters, and its minimum over t for a fixed s is the
// clamped projection: a golden-section search over s on that exact inner minimum finds the
// global minimum (unlike FCL, no case analysis of parallel or crossing segments).
double analytic_capsule_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1, double r) {
  const Vec3 db = b1 - b0;
  auto inner = [&](double s) {
    const Vec3 p = a0 + s * (a1 - a0);
    const double t = std::clamp((p - b0).dot(db) / db.squaredNorm(), 0.0, 1.0);
    return (p - b0 - t * db).norm();
  };
  double lo = 0.0, hi = 1.0;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = inner(x1), f2 = inner(x2);
  for (int k = 0; k < 200; ++k) {
    if (f1 < f2) {
      hi = x2; x2 = x1; f2 = f1; x1 = hi - g * (hi - lo); f1 = inner(x1);
    } else {
      lo = x1; x1 = x2; f1 = f2; x2 = lo + g * (hi - lo); f2 = inner(x2);
    }
  }
  const double best = std::min({inner(0.0), inner(1.0), inner(0.5 * (lo + hi))});
  return best - 2.0 * r;
}

double analytic_link_distance(const ChainModel& m, const ChainData& d, int i, int j) {
  auto end = [&](int b, double z) { return Vec3(d.world_p[b] + d.world_R[b].col(2) * z); };
  return analytic_capsule_distance(end(i, 0), end(i, m.length_m[i]), end(j, 0), end(j, m.length_m[j]),
                                   m.link_radius_m);
}

// Twelve 6 mm links, every joint about x (a planar chain), stops at 60 degrees: ordered 50
// degrees each, the chain curls into a polygon whose exterior angle (the servos reach about 35
// degrees against the sheath) closes it after about ten links, so links 11 and 12 would lie on
// links 1 and 2. The default springs hold
// about 0.15 N mm at the straight pose, 17 degrees against the default sheath: a sheath ten
// times softer and springs prestrained by 1.5 mm instead of 1 curl the chain in a few seconds.
SimulationModel curling_model(bool self_collision) {
  ChainDesign d;
  d.links.lengths_mm.assign(12, 6.0);
  d.joints.axis_pattern = AxisPattern::Explicit;
  d.joints.axes.assign(12, endoproto::JointAxis::X);
  d.joints.limit_deg = 60.0;
  d.joints.stiffness_Nmm_per_rad = 0.05;
  d.sma.prestrain_mm = 1.5;
  SimulationModel m = model_from_design(d);
  m.self_collision.enabled = self_collision;
  return m;
}

struct CurlResult {
  double min_distance_m = 1e9;     // analytic, over the run and the checked pairs
  double max_fcl_error_m = 0.0;    // |FCL - analytic| at the samples
  double final_head_angle_deg = 0;
};

CurlResult curl(bool self_collision, double duration_s) {
  const SimulationModel m = curling_model(self_collision);
  SimulationOptions o;
  o.dt_s = stable_time_step(m, true);  // the contact bound covers the pair penalty too
  Simulation sim(m, o);
  const int N = m.chain.n_links;
  sim.set_joint_orders(Eigen::VectorXd::Constant(N + 1, 50.0 * kDeg));
  const SelfCollision probe(m.chain, m.self_collision);
  ChainData d(sim.model().chain);
  CurlResult r;
  const long steps = std::lround(duration_s / o.dt_s);
  for (long k = 0; k < steps; ++k) {
    sim.step();
    if (k % 20 != 0 && k != steps - 1) continue;
    Eigen::VectorXd q = sim.q(), qd = sim.qd();
    forward_kinematics(sim.model().chain, d, q, qd);
    for (int i = 1; i <= N; ++i)
      for (int j = i + 2; j <= N; ++j) {
        if (!probe.checks_pair(i, j)) continue;
        const double a = analytic_link_distance(sim.model().chain, d, i, j);
        r.min_distance_m = std::min(r.min_distance_m, a);
        if (k % 200 == 0) r.max_fcl_error_m = std::max(r.max_fcl_error_m, std::abs(probe.distance(d, i, j) - a));
      }
  }
  double sum = 0.0;
  for (int j = 1; j <= N; ++j) sum += sim.q()[j];
  r.final_head_angle_deg = sum / kDeg;
  return r;
}

}  // namespace

TEST(SelfCollision, FclCapsuleDistanceMatchesTheClosestPointsOfTheAxes) {
  // Fixed poses of a 3-link chain: crossing, parallel, end-to-side and overlapping pairs of
  // links 1 and 3, from joint angles that fold the chain.
  ChainDesign des;
  des.links.lengths_mm = {10.0, 4.0, 10.0};
  des.joints.axis_pattern = AxisPattern::Explicit;
  des.joints.axes = {endoproto::JointAxis::X, endoproto::JointAxis::X, endoproto::JointAxis::Y};
  des.joints.limit_deg = 180.0;
  SimulationModel m = model_from_design(des);
  const SelfCollision sc(m.chain, m.self_collision);
  ASSERT_TRUE(sc.checks_pair(1, 3));
  ChainData d(m.chain);
  Eigen::VectorXd qd = Eigen::VectorXd::Zero(4);
  int overlapping = 0, separated = 0;
  for (double a2 : {60.0, 90.0, 120.0, 150.0, 175.0, 179.0})
    for (double a3 : {-80.0, -30.0, 0.0, 45.0, 90.0}) {
      Eigen::VectorXd q(4);
      q << 0.0, 10.0 * kDeg, a2 * kDeg, a3 * kDeg;
      forward_kinematics(m.chain, d, q, qd);
      Vec3 p1, p3;
      const double fcl = sc.distance(d, 1, 3, &p1, &p3);
      const double truth = analytic_link_distance(m.chain, d, 1, 3);
      EXPECT_NEAR(fcl, truth, 1e-9) << a2 << " " << a3;
      // The witness points are d apart.
      EXPECT_NEAR((p3 - p1).norm(), std::abs(truth), 1e-9) << a2 << " " << a3;
      (truth < 0 ? overlapping : separated)++;
    }
  EXPECT_GT(overlapping, 3);
  EXPECT_GT(separated, 3);
  // Parallel legs of a hairpin (joints 2 and 3 about x, 90 degrees each): links 1 and 3
  // antiparallel at the 4 mm of link 2 apart, capsule distance 4 - 2 r = 1 mm.
  des.joints.axes = {endoproto::JointAxis::X, endoproto::JointAxis::X, endoproto::JointAxis::X};
  const SimulationModel hm = model_from_design(des);
  const SelfCollision hsc(hm.chain, hm.self_collision);
  ChainData hd(hm.chain);
  Eigen::VectorXd q(4);
  q << 0.0, 0.0, 90.0 * kDeg, 90.0 * kDeg;
  forward_kinematics(hm.chain, hd, q, qd);
  EXPECT_NEAR(hsc.distance(hd, 1, 3), 0.004 - 2 * hm.chain.link_radius_m, 1e-12);
}

TEST(SelfCollision, ExcludesNeighboursAndPairsTouchingInTheStraightChain) {
  ChainDesign des;
  des.links.lengths_mm = {6.0, 2.5, 6.0, 6.0, 6.0};  // diameter 3: link 2 shorter than it
  const SimulationModel m = model_from_design(des);
  const SelfCollision sc(m.chain, m.self_collision);
  EXPECT_FALSE(sc.checks_pair(1, 2));
  EXPECT_FALSE(sc.checks_pair(1, 3));  // 2.5 mm apart along the axis, less than 2 r
  EXPECT_TRUE(sc.checks_pair(2, 4));
  EXPECT_TRUE(sc.checks_pair(1, 4));
  EXPECT_TRUE(sc.checks_pair(5, 1));
}

TEST(SelfCollision, CurlingChainCannotPassThroughItself) {
  const CurlResult on = curl(true, 3.0);
  const CurlResult off = curl(false, 3.0);
  std::printf("curling 12-link chain: min capsule distance %.4f mm with self-collision, %.4f mm without; "
              "FCL vs analytic max error %.2e mm; total bend %.1f / %.1f deg\n",
              on.min_distance_m * 1e3, off.min_distance_m * 1e3, on.max_fcl_error_m * 1e3,
              on.final_head_angle_deg, off.final_head_angle_deg);
  const double r = 1.5e-3;
  // Without the switch the polygon closes through its own links: overlap beyond a radius.
  EXPECT_LT(off.min_distance_m, -r);
  // With it, the links stop at the contact: the overlap is the penalty's compliance under the
  // SMA torques (0.1 to 0.2 N mm per joint over lever arms of centimetres: about 0.1 N, 0.2 mm
  // at 500 N/m), an order of magnitude short of passing through (2 r).
  EXPECT_GT(on.min_distance_m, -0.25 * r);
  // Blocked: the chain cannot complete its curl.
  EXPECT_LT(on.final_head_angle_deg, off.final_head_angle_deg - 10.0);
  EXPECT_LT(on.max_fcl_error_m, 1e-9);
}

TEST(SelfCollision, StepWithLinksInContactAllocatesNothing) {
  const SimulationModel m = curling_model(true);
  SimulationOptions o;
  o.dt_s = stable_time_step(m, true);  // the contact bound covers the pair penalty too
  Simulation sim(m, o);
  sim.set_joint_orders(Eigen::VectorXd::Constant(13, 50.0 * kDeg));
  const long steps = std::lround(3.0 / o.dt_s);
  for (long k = 0; k < steps; ++k) sim.step();
  ASSERT_GT(sim.self_contact().active_pairs, 0);
  const long before = allocation_count();
  for (int k = 0; k < 200; ++k) sim.step();
  EXPECT_EQ(allocation_count() - before, 0);
  EXPECT_GT(sim.self_contact().narrow_phase_pairs, 0);
}

TEST(SelfCollision, PairsLeftOutAreApartOnRandomFoldedChains) {
  // Thirty 6 mm links, alternating axes, random joint angles up to 150 degrees (stops opened):
  // chains folded onto themselves. The pair forces against every checked pair's analytic
  // capsule distance (k times the overlap, at rest): the bounding-sphere test and the links it
  // skips by the chain's length bound leave no overlapping pair out, while passing far fewer
  // pairs to FCL than there are. Tolerance 1e-9 relative on the total force: FCL against the
  // analytic distance, 1e-9 mm.
  ChainDesign des;
  des.links.lengths_mm.assign(30, 6.0);
  des.joints.limit_deg = 180.0;
  const SimulationModel m = model_from_design(des);
  const SelfCollision sc(m.chain, m.self_collision);
  ChainData d(m.chain);
  const int N = m.chain.n_links;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-150.0 * kDeg, 150.0 * kDeg);
  long narrow = 0, checked = 0, overlapping = 0;
  for (int trial = 0; trial < 300; ++trial) {
    Eigen::VectorXd q(N + 1), qd = Eigen::VectorXd::Zero(N + 1);
    q[0] = 0.0;
    for (int j = 1; j <= N; ++j) q[j] = angle(rng);
    forward_kinematics(m.chain, d, q, qd);
    for (auto& f : d.f_ext) f.setZero();
    SelfCollisionSummary s;
    sc.accumulate(m.chain, d, s);
    int count = 0;
    double total = 0.0;
    for (int i = 1; i <= N; ++i)
      for (int j = i + 2; j <= N; ++j) {
        if (!sc.checks_pair(i, j)) continue;
        ++checked;
        const double a = analytic_link_distance(m.chain, d, i, j);
        if (a < 0.0) {
          ++count;
          total += m.self_collision.stiffness_N_m * -a;
        }
      }
    EXPECT_EQ(s.active_pairs, count) << "trial " << trial;
    EXPECT_NEAR(s.total_force_N, total, 1e-9 * std::max(total, 1e-6)) << "trial " << trial;
    narrow += s.narrow_phase_pairs;
    overlapping += count;
  }
  std::printf("random folded chains: %ld overlapping pairs, %ld pairs to FCL of %ld checked\n", overlapping,
              narrow, checked);
  EXPECT_GT(overlapping, 100);
  EXPECT_LT(narrow, checked / 4);
}
