// The live navigation session (stages/simulate/live_session.hpp) on analytic ducts: standing still,
// the pushed insertion against its closed form, the insertion's bounds, follow against a duct run
// (an independent loop over the same simulator), manual bending, divergence, reset, and the
// step rate on the S-tube case's duct with contact (printed).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "formats/error.hpp"
#include "stages/simulate/live_session.hpp"
#include "stages/render/head_camera.hpp"
#include "stages/simulate/duct_run.hpp"
#include "tests/navigate/navigate_ducts.hpp"
#include "tests/support/sanitizers.hpp"

using namespace endoproto;
using namespace endoproto::nav;
namespace ducts = endoproto::testing;
using ducts::Duct;

namespace {

SessionInputs inputs_for(const Duct& duct, const ChainDesign& design) {
  SessionInputs in;
  in.grid = &duct.grid;
  in.centreline = &duct.centreline;
  in.design = design;
  return in;
}

ChainDesign three_links() {
  ChainDesign d;
  d.links.lengths_mm = {10, 10, 10};
  return d;
}

Command push(double v, std::uint64_t seq = 0) {
  Command c;
  c.kind = Command::Kind::Push;
  c.speed_mm_s = v;
  c.seq = seq;
  return c;
}

Command controller(NavController n) {
  Command c;
  c.kind = Command::Kind::Controller;
  c.controller = n;
  return c;
}

Command bend(double x, double y) {
  Command c;
  c.kind = Command::Kind::Bend;
  c.bend_x = x;
  c.bend_y = y;
  return c;
}

Command simple(Command::Kind k) {
  Command c;
  c.kind = k;
  return c;
}

constexpr double kRad = 180.0 / std::numbers::pi;

}  // namespace

// No command: nothing moves, exactly (no gravity, no power, no contact on the straight chain).
TEST(Session, StillSessionStaysStill) {
  const Duct duct = ducts::straight_tube();
  Session s(inputs_for(duct, three_links()), SessionOptions{});
  s.advance_to(0.5);
  const Snapshot snap = s.snapshot();
  EXPECT_GE(snap.time_s, 0.5);
  EXPECT_LT(snap.time_s, 0.5 + s.dt_s() + 1e-12);
  EXPECT_EQ(snap.step, s.step());
  EXPECT_EQ(snap.insertion_mm, 0.0);
  EXPECT_EQ(snap.speed_mm_s, 0.0);
  EXPECT_EQ(snap.total_force_N, 0.0);
  EXPECT_FALSE(snap.warning);
  // The head at the centreline's source, looking along +z (tolerance 1e-9 mm).
  EXPECT_LT((snap.head_tip_mm - Eigen::Vector3d(0, 0, 0)).norm(), 1e-9);
  EXPECT_LT((snap.head_axes.col(2) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  ASSERT_EQ(snap.links.size(), 3u);
  EXPECT_LT((snap.links[0].proximal_mm - Eigen::Vector3d(0, 0, -30)).norm(), 1e-9);
  const ChainTrajectory& t = s.trajectory();
  ASSERT_GT(t.samples(), 40u);
  for (double a : t.joint_angle_deg) EXPECT_EQ(a, 0.0);
  for (double x : t.insertion_mm) EXPECT_EQ(x, 0.0);
}

// Pushed at v from t = 0, the prescribed insertion is s = v (t - T / 2) once the half-cosine ramp
// (T = 0.05 s) is over (tolerance 1e-6 mm, the implicit scheme integrating a prescribed speed);
// pushing past max_insertion_mm stops at it and pulling stops at 0, both within two steps'
// travel (2 |v| dt).
TEST(Session, PushReachesVTAndStopsAtTheBounds) {
  const Duct duct = ducts::straight_tube();
  Session s(inputs_for(duct, three_links()), SessionOptions{});
  s.apply(push(10.0, 7));
  s.advance_to(1.0);
  const double t = s.time_s();
  EXPECT_NEAR(s.snapshot().insertion_mm, 10.0 * (t - 0.025), 1e-6);
  EXPECT_NEAR(s.snapshot().speed_mm_s, 10.0, 1e-9);
  EXPECT_EQ(s.snapshot().last_seq, 7u);
  EXPECT_DOUBLE_EQ(s.max_insertion_mm(), 30.0);  // the chain's length: the tube is 80 mm long
  const double v = 20.0, tol = 2 * v * s.dt_s();
  s.apply(push(v));
  s.advance_to(t + 2.0);
  EXPECT_NEAR(s.snapshot().insertion_mm, 30.0, tol);
  EXPECT_LE(s.snapshot().insertion_mm, 30.0 + tol);
  EXPECT_EQ(s.snapshot().speed_mm_s, 0.0);
  s.apply(push(-v));
  s.advance_to(s.time_s() + 2.5);
  EXPECT_NEAR(s.snapshot().insertion_mm, 0.0, tol);
  EXPECT_NEAR(s.snapshot().speed_mm_s, 0.0, 1e-9);
  // Pulling again at the bound stays there.
  s.apply(push(-v));
  s.advance_to(s.time_s() + 0.5);
  EXPECT_NEAR(s.snapshot().insertion_mm, 0.0, tol);
  EXPECT_TRUE(s.error().empty());
}

// Follow in a session pushed at a constant speed from t = 0 is the duct run with the same
// settings (fixed implicit steps, the same control and sample periods): an independent loop
// over the same simulator; every common sample equal (tolerance 0: the same operations).
TEST(Session, FollowMatchesRunInDuct) {
  const Duct& duct = ducts::s_tube();
  const ChainDesign design = ducts::short_design();
  const double v = 8.0, duration = 5.0;
  Session s(inputs_for(duct, design), SessionOptions{});
  s.apply(controller(NavController::Follow));
  s.apply(push(v));
  s.advance_to(duration - 1e-9);
  ASSERT_TRUE(s.error().empty()) << s.error();

  sim::SimulationModel model = sim::model_from_design(design, "design");
  const sim::DuctEntry entry = sim::duct_entry(duct.centreline, duct.grid, v * duration, 1.5, "centreline");
  sim::place_at_entry(model, entry);
  sim::DuctRunOptions o;
  o.sim.grid = &duct.grid;
  o.sim.integrator = sim::Integrator::Implicit;
  o.sim.dt_s = sim::implicit_time_step(model);
  o.sim.quiet_step_s = 0.0;
  o.sim.base = sim::BaseDrive::Speed;
  o.sim.insertion_speed_m_s = v * 1e-3;
  o.sim.max_insertion_force_N = design.base.max_insertion_force_N;
  o.controller = ControllerType::Follow;
  o.duration_s = duration;
  const sim::DuctRunResult r = sim::run_in_duct(model, duct.centreline, entry, o);

  const ChainTrajectory& a = s.trajectory();
  const ChainTrajectory& b = r.trajectory;
  ASSERT_EQ(a.samples(), b.samples());
  double max_force = 0.0;
  for (std::size_t i = 0; i < a.samples(); ++i) {
    ASSERT_EQ(a.time_s[i], b.time_s[i]) << i;
    ASSERT_EQ(a.insertion_mm[i], b.insertion_mm[i]) << i;
  }
  for (std::size_t i = 0; i < a.joint_angle_deg.size(); ++i) {
    ASSERT_EQ(a.joint_angle_deg[i], b.joint_angle_deg[i]) << i;
    ASSERT_EQ(a.contact_force_N[i], b.contact_force_N[i]) << i;
    max_force = std::max(max_force, a.contact_force_N[i]);
  }
  // The comparison covers bent joints and contact, not a straight free chain.
  double max_angle = 0.0;
  for (double x : a.joint_angle_deg) max_angle = std::max(max_angle, std::abs(x));
  std::printf("[follow] 39.8 mm into the S-tube: max joint angle %.2f deg, max link force %.4f N\n", max_angle,
              max_force);
  EXPECT_GT(max_angle, 5.0);
}

// Manual: bending +1 about x turns the head's x joint towards +limit and the view with it;
// released, the head straightens and the joints behind it take the bend where the head made it
// (follow-the-leader): 10 mm further in (two links), the x joint two behind; a bend -1 about y
// turns the head's y joint the other way. Joint angles within the measured response (the SMA
// joints lag their orders by about a second): 8 degrees of the 30 ordered.
TEST(Session, ManualBendingTurnsTheHeadAndTheChainFollowsIt) {
  const Duct duct = ducts::straight_tube(12.0, 80.0);
  Session s(inputs_for(duct, ducts::short_design()), SessionOptions{});
  const int N = 10;  // short-10-links alternates x, y from joint 1: joint 9 is the head's x joint, 10 its y
  s.apply(controller(NavController::Manual));
  s.apply(push(5.0));
  s.advance_to(1.0);
  const Eigen::Vector3d z0 = s.snapshot().head_axes.col(2);
  s.apply(bend(1.0, 0.0));
  s.advance_to(3.0);
  ASSERT_TRUE(s.error().empty()) << s.error();
  const ChainTrajectory& t = s.trajectory();
  auto angle = [&](int joint) { return t.angle_deg(t.samples() - 1, joint); };
  std::printf("[manual] t 3 s, after 2 s of bend +1: head x joint %.2f deg, y joint %.2f deg\n", angle(N - 1),
              angle(N));
  EXPECT_GT(angle(N - 1), 8.0);
  EXPECT_LT(std::abs(angle(N)), 1.0);
  const double turned_deg = std::acos(std::clamp(s.snapshot().head_axes.col(2).dot(z0), -1.0, 1.0)) * kRad;
  EXPECT_GT(turned_deg, 8.0);
  s.apply(bend(0.0, 0.0));
  s.advance_to(5.0);
  std::printf("[manual] t 5 s: x joints 1, 3, .. 9: %.2f %.2f %.2f %.2f %.2f\n", angle(1), angle(3), angle(5),
              angle(7), angle(9));
  EXPECT_GT(angle(N - 3), 8.0);
  s.advance_to(7.0);
  std::printf("[manual] t 7 s: x joints 1, 3, .. 9: %.2f %.2f %.2f %.2f %.2f\n", angle(1), angle(3), angle(5),
              angle(7), angle(9));
  EXPECT_GT(angle(N - 5), 8.0);
  EXPECT_LT(std::abs(angle(N - 1)), 5.0);
  s.apply(bend(0.0, -1.0));
  s.advance_to(9.0);
  std::printf("[manual] t 9 s, after 2 s of bend y -1: head y joint %.2f deg\n", angle(N));
  EXPECT_LT(angle(N), -8.0);
  EXPECT_TRUE(s.error().empty()) << s.error();
}

// The snapshot's links and camera are the renderer's kinematics (render::link_poses, head_pose)
// of the same insertion and joint angles, from the centreline alone: the head camera a client
// draws from a snapshot is the one endoproto-render draws from the recorded trajectory
// (tolerance 1e-9 mm, 1e-12 on the axes' unit vectors), here with bent joints in the S-tube.
TEST(Session, SnapshotPosesAreTheRenderersKinematics) {
  const Duct& duct = ducts::s_tube();
  const ChainDesign design = ducts::short_design();
  Session s(inputs_for(duct, design), SessionOptions{});
  s.apply(controller(NavController::Follow));
  s.apply(push(10.0));
  s.advance_to(3.0);
  s.apply(controller(NavController::Manual));
  s.apply(bend(0.7, -0.4));
  s.advance_to(3.5);
  const Snapshot snap = s.snapshot();
  std::vector<double> angles_deg(10, 0.0);
  double max_angle = 0.0;
  // The joint angles of the current state: the last sample is at the current time (3.5 s is a
  // multiple of the sample period).
  const ChainTrajectory& t = s.trajectory();
  ASSERT_EQ(t.time_s.back(), snap.time_s);
  for (int j = 1; j <= 10; ++j) {
    angles_deg[static_cast<std::size_t>(j - 1)] = t.angle_deg(t.samples() - 1, j);
    max_angle = std::max(max_angle, std::abs(angles_deg[static_cast<std::size_t>(j - 1)]));
  }
  EXPECT_GT(max_angle, 5.0);
  const render::DuctEntryPose entry = render::duct_entry_pose(duct.centreline);
  const render::HeadPose head = render::head_pose(design, entry, t.insertion_mm.back(), angles_deg.data());
  EXPECT_LT((head.tip_mm - snap.head_tip_mm).norm(), 1e-9);
  EXPECT_LT((head.axes - snap.head_axes).cwiseAbs().maxCoeff(), 1e-12);
  const std::vector<render::LinkPose> links = render::link_poses(design, entry, t.insertion_mm.back(), angles_deg.data());
  ASSERT_EQ(links.size(), snap.links.size());
  for (std::size_t i = 0; i < links.size(); ++i) {
    EXPECT_LT((links[i].proximal_mm - snap.links[i].proximal_mm).norm(), 1e-9) << i;
    EXPECT_LT((links[i].distal_mm - snap.links[i].distal_mm).norm(), 1e-9) << i;
  }
}

// With a target on the centreline 35 mm from the source, follow plans the path to it and the
// snapshot reports the head's tip reaching its ball (radius 4 mm, the duct's radius there:
// endoproto-simulate's default); a target outside the lumen is refused when the session is made.
TEST(Session, FollowReachesATargetAndTheSnapshotSaysSo) {
  const Duct& duct = ducts::s_tube();
  SessionInputs in = inputs_for(duct, ducts::short_design());
  const CentrelineBranch& b = duct.centreline.branches.front();
  std::size_t k = 0;
  while (k + 1 < b.points.size() && b.points[k].arc_mm < 35.0) ++k;
  in.target_mm = b.points[k].position_mm;
  in.target_radius_mm = 4.0;
  Session s(in, SessionOptions{});
  EXPECT_FALSE(s.snapshot().target_reached);
  // The head's tip starts at the source (tolerance 1e-9 mm).
  EXPECT_NEAR(*s.snapshot().target_distance_mm, (*in.target_mm - s.entry().source_mm).norm(), 1e-9);
  s.apply(controller(NavController::Follow));
  s.apply(push(5.0));
  double reached_at = -1.0, closest = 1e9;
  while (s.time_s() < 9.0 && reached_at < 0.0) {
    s.advance_to(s.time_s() + 0.01);
    const Snapshot snap = s.snapshot();
    closest = std::min(closest, *snap.target_distance_mm);
    EXPECT_EQ(snap.target_reached, *snap.target_distance_mm <= 4.0);
    if (snap.target_reached) reached_at = snap.time_s;
  }
  std::printf("[target] reached at %.2f s (insertion %.1f mm), closest %.2f mm\n", reached_at,
              s.snapshot().insertion_mm, closest);
  EXPECT_GT(reached_at, 0.0);
  EXPECT_TRUE(s.error().empty()) << s.error();
  in.target_mm = Eigen::Vector3d(40, 40, 0);
  EXPECT_THROW({ Session outside(in, SessionOptions{}); }, FormatError);
}

// A session that diverges reports it in the snapshot, stands still, and a Reset brings it back.
TEST(Session, DivergenceIsReportedNotThrown) {
  // A tube 0.5 mm wider than the chain's radius, a wall a thousand times softer than the design's:
  // the head bent by its joints into the wall goes through it (deeper than the link radius).
  const Duct duct = ducts::straight_tube(2.0, 80.0);
  ChainDesign design = ducts::short_design();
  design.contact.stiffness_N_per_mm = 0.0005;
  Session s(inputs_for(duct, design), SessionOptions{});
  s.apply(controller(NavController::Manual));
  s.apply(bend(1.0, 1.0));
  s.apply(push(5.0));
  ASSERT_NO_THROW(s.advance_to(4.0));
  const Snapshot snap = s.snapshot();
  ASSERT_FALSE(snap.error.empty());
  std::printf("[divergence] %s\n", snap.error.c_str());
  const long steps = s.step();
  s.advance_to(2.0);
  s.apply(push(5.0));
  s.advance_steps(100);
  EXPECT_EQ(s.step(), steps);
  s.apply(simple(Command::Kind::Reset));
  EXPECT_TRUE(s.snapshot().error.empty());
  EXPECT_EQ(s.step(), 0);
  EXPECT_EQ(s.time_s(), 0.0);
  EXPECT_EQ(s.trajectory().samples(), 0u);
  s.advance_steps(10);
  EXPECT_EQ(s.step(), 10);
  EXPECT_EQ(s.snapshot().insertion_mm, 0.0);
}

// Pause stops time; resume goes on; Reset restarts the session as new (the same trajectory as
// a new session given the same commands, tolerance 0) and keeps the log of every command.
TEST(Session, PauseResumeAndReset) {
  const Duct duct = ducts::straight_tube();
  Session s(inputs_for(duct, three_links()), SessionOptions{});
  s.apply(push(10.0));
  s.advance_steps(100);
  s.apply(simple(Command::Kind::Pause));
  s.advance_to(10.0);
  s.advance_steps(50);
  EXPECT_EQ(s.step(), 100);
  EXPECT_TRUE(s.snapshot().paused);
  s.apply(simple(Command::Kind::Resume));
  s.advance_steps(50);
  EXPECT_EQ(s.step(), 150);
  s.apply(simple(Command::Kind::Reset));
  s.apply(push(10.0));
  s.advance_steps(150);
  Session fresh(inputs_for(duct, three_links()), SessionOptions{});
  fresh.apply(push(10.0));
  fresh.advance_steps(150);
  EXPECT_EQ(s.trajectory().insertion_mm, fresh.trajectory().insertion_mm);
  EXPECT_EQ(s.trajectory().time_s, fresh.trajectory().time_s);
  ASSERT_EQ(s.log().size(), 5u);
  EXPECT_EQ(s.log()[1].step, 100);
  EXPECT_EQ(s.log()[2].step, 100);
  EXPECT_EQ(s.log()[3].step, 150);
  EXPECT_EQ(s.log()[4].step, 0);
}

// Steps per second of a session on the S-tube case's duct with contact (8 mm/s for 4 s: the
// chain loads the wall in the first bend), passive and with the agents. Printed; the bound
// asked here is 10 times real time (the simulator's duct runs do over 100 times).
TEST(Session, RunsFasterThanRealTimeWithContact) {
  const Duct& duct = ducts::s_tube();
  for (NavController n : {NavController::Passive, NavController::Agents}) {
    Session s(inputs_for(duct, ducts::short_design()), SessionOptions{});
    s.apply(controller(n));
    s.apply(push(8.0));
    const auto t0 = std::chrono::steady_clock::now();
    s.advance_to(4.0);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(s.error().empty()) << s.error();
    double max_force = 0.0;
    for (double f : s.trajectory().contact_force_N) max_force = std::max(max_force, f);
    std::printf("[rate %s] %ld steps in %.3f s: %.0f steps/s, %.1f x real time; max link force %.4f N\n",
                controller_name(n), s.step(), wall_s, s.step() / wall_s, s.time_s() / wall_s, max_force);
    EXPECT_GT(max_force, 0.0);
#if !ENDOPROTO_TEST_ASAN  // the sanitizers slow the step some thirtyfold
    EXPECT_GT(s.time_s() / wall_s, 10.0);
#endif
  }
}
