// The camera on the simulated chain's head: analytic poses (straight chain, one bent joint), the
// simulator's own forward kinematics as an independent peer (when that stage is built), and
// refused input.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "formats/centreline.hpp"
#include "formats/error.hpp"
#include "stages/render/head_camera.hpp"

#ifdef ENDOPROTO_HAVE_SIMULATE
#include "stages/simulate/chain_data.hpp"
#include "stages/simulate/duct_run.hpp"
#include "stages/simulate/dynamics.hpp"
#include "stages/simulate/model_from_design.hpp"
#endif

using namespace endoproto;
using namespace endoproto::render;

namespace {

constexpr double kPi = std::numbers::pi;

ChainDesign design_of(std::vector<double> lengths) {
  ChainDesign d;
  d.links.lengths_mm = std::move(lengths);
  return d;
}

TEST(HeadCamera, StraightChainEndsAtTheSourcePlusTheInsertion) {
  const ChainDesign d = design_of({10, 8, 6});
  // An entry running inferiorly (-z), as the aorta's does.
  const DuctEntryPose entry{{-200.0, -150.0, 30.0}, {0.0, 0.0, -1.0}};
  const double zero[3] = {0, 0, 0};
  for (double s : {0.0, 5.0, 17.5}) {
    const HeadPose h = head_pose(d, entry, s, zero);
    EXPECT_LT((h.tip_mm - (entry.source_mm + s * entry.tangent)).norm(), 1e-12);
    EXPECT_LT((h.axes.col(2) - entry.tangent).norm(), 1e-12);
    // Base x is world x made orthogonal to the tangent; y = z x x: anterior (-y, LPS) here.
    EXPECT_LT((h.axes.col(0) - Eigen::Vector3d::UnitX()).norm(), 1e-12);
    EXPECT_LT((h.axes.col(1) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  }
}

TEST(HeadCamera, OneBentJointTurnsTheLinksBeyondIt) {
  // Joints alternate x, y, x: joint 2 turns links 2 and 3 about the y axis by 30 degrees.
  const ChainDesign d = design_of({10, 8, 6});
  const DuctEntryPose entry{{1.0, 2.0, 3.0}, {0.0, 0.0, 1.0}};
  const double angles[3] = {0.0, 30.0, 0.0};
  const double s = 4.0;
  const HeadPose h = head_pose(d, entry, s, angles);
  const Eigen::Vector3d bent(std::sin(kPi / 6), 0.0, std::cos(kPi / 6));
  // Base at source - 24 z, carriage + s, link 1 straight (10 mm), links 2 and 3 bent (14 mm).
  const Eigen::Vector3d tip = entry.source_mm + (s - 24.0 + 10.0) * Eigen::Vector3d::UnitZ() + 14.0 * bent;
  EXPECT_LT((h.tip_mm - tip).norm(), 1e-12);
  EXPECT_LT((h.axes.col(2) - bent).norm(), 1e-12);
  EXPECT_LT((h.axes.col(1) - Eigen::Vector3d::UnitY()).norm(), 1e-12);

  // Cameras of a trajectory: one per `every`-th sample, at the head's tip, looking along it.
  ChainTrajectory t;
  t.links = 3;
  const double forces[3] = {0, 0, 0};
  for (int k = 0; k < 5; ++k) t.append(0.1 * k, s, angles, forces);
  const auto cams = head_cameras(t, d, entry, 80.0, 2);
  ASSERT_EQ(cams.size(), 3u);
  for (const Camera& c : cams) {
    EXPECT_LT((c.position_mm - tip).norm(), 1e-12);
    EXPECT_LT((c.forward - bent).norm(), 1e-12);
    EXPECT_EQ(c.fov_deg, 80.0);
  }
}

TEST(HeadCamera, EntryIsTheSourcePointAndTangent) {
  Centreline c;
  CentrelineBranch b;
  for (int i = 0; i <= 10; ++i) {
    CentrelinePoint p;
    p.position_mm = Eigen::Vector3d(5.0, 6.0, 7.0 - i);
    p.radius_mm = 3.0;
    b.points.push_back(p);
  }
  c.branches.push_back(b);
  build_nodes(c);
  const DuctEntryPose e = duct_entry_pose(c, "cl.vtp");
  EXPECT_LT((e.source_mm - Eigen::Vector3d(5, 6, 7)).norm(), 1e-12);
  EXPECT_LT((e.tangent - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  // A source 1 mm off the axis of a duct of radius 3 mm along -z, hooking to it: the pose keeps
  // the source point and takes the duct's axis, as the simulator does (branch_start_axis), not
  // the hook's tangent across the duct (over 30 degrees off). The least-squares tilt of one
  // point 1 mm off among 13 over 6 mm is 5.3 degrees; tolerance 6.
  Centreline hooked;
  CentrelineBranch hb;
  CentrelinePoint p0;
  p0.position_mm = Eigen::Vector3d(6.0, 6.0, 7.0);
  p0.radius_mm = 3.0;
  hb.points.push_back(p0);
  for (int i = 1; i <= 20; ++i) {
    CentrelinePoint p;
    p.position_mm = Eigen::Vector3d(5.0, 6.0, 7.0 - 0.5 * i);
    p.radius_mm = 3.0;
    hb.points.push_back(p);
  }
  hooked.branches.push_back(hb);
  build_nodes(hooked);
  const DuctEntryPose he = duct_entry_pose(hooked, "cl.vtp");
  EXPECT_LT((he.source_mm - p0.position_mm).norm(), 1e-12);
  EXPECT_LT(std::acos(std::min(1.0, -he.tangent.z())) * 180.0 / kPi, 6.0);
  EXPECT_GT(std::acos(std::min(1.0, -hooked.branches[0].points[0].tangent.z())) * 180.0 / kPi, 30.0);
  Centreline none;
  none.branches.push_back(b);
  try {
    duct_entry_pose(none, "cl.vtp");
    FAIL();
  } catch (const FormatError& err) {
    EXPECT_NE(std::string(err.what()).find("cl.vtp: nodes:"), std::string::npos) << err.what();
  }
}

TEST(HeadCamera, AgreesWithTheSimulatorsKinematics) {
#ifndef ENDOPROTO_HAVE_SIMULATE
  GTEST_SKIP() << "the simulate stage is not built: no peer to compare with";
#else
  ChainDesign d = design_of({6, 12, 8, 10, 4, 14});
  const DuctEntryPose entry{{-210.0, -160.0, 25.0}, Eigen::Vector3d(0.3, -0.2, -0.93).normalized()};
  sim::SimulationModel model = sim::model_from_design(d);
  sim::DuctEntry de;
  de.source_mm = entry.source_mm;
  de.tangent = entry.tangent;
  de.longest_path_mm = 1000.0;
  sim::place_at_entry(model, de);
  sim::ChainData data(model.chain);
  const int n = d.link_count();
  Eigen::VectorXd q(n + 1), qd = Eigen::VectorXd::Zero(n + 1);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> angles(static_cast<std::size_t>(n));
    const double insertion = 1.7 * trial;
    q[0] = insertion * 1e-3;
    for (int j = 1; j <= n; ++j) {
      angles[static_cast<std::size_t>(j - 1)] = 25.0 * std::sin(0.7 * trial + 1.3 * j);
      q[j] = angles[static_cast<std::size_t>(j - 1)] * kPi / 180.0;
    }
    sim::forward_kinematics(model.chain, data, q, qd);
    const Eigen::Vector3d tip_m =
        data.world_p[static_cast<std::size_t>(n)] +
        data.world_R[static_cast<std::size_t>(n)] * Eigen::Vector3d(0, 0, model.chain.length_m[static_cast<std::size_t>(n)]);
    const HeadPose h = head_pose(d, entry, insertion, angles.data());
    // The simulator works in metres: 1e-9 mm is far above its rounding (~1e-13 m).
    EXPECT_LT((h.tip_mm - 1e3 * tip_m).norm(), 1e-9) << "trial " << trial;
    EXPECT_LT((h.axes - data.world_R[static_cast<std::size_t>(n)]).norm(), 1e-12) << "trial " << trial;
    // Every link, as the overview draws the chain: its joint, its distal face and its axes.
    const std::vector<LinkPose> links = link_poses(d, entry, insertion, angles.data());
    ASSERT_EQ(links.size(), static_cast<std::size_t>(n));
    for (std::size_t j = 1; j <= static_cast<std::size_t>(n); ++j) {
      const Eigen::Vector3d distal_m =
          data.world_p[j] + data.world_R[j] * Eigen::Vector3d(0, 0, model.chain.length_m[j]);
      EXPECT_LT((links[j - 1].proximal_mm - 1e3 * data.world_p[j]).norm(), 1e-9) << "trial " << trial << " link " << j;
      EXPECT_LT((links[j - 1].distal_mm - 1e3 * distal_m).norm(), 1e-9) << "trial " << trial << " link " << j;
      EXPECT_LT((links[j - 1].axes - data.world_R[j]).norm(), 1e-12) << "trial " << trial << " link " << j;
    }
  }
#endif
}

TEST(HeadCamera, RefusesMismatchedOrInvalidTrajectories) {
  const ChainDesign d = design_of({10, 8, 6});
  const DuctEntryPose entry;
  ChainTrajectory t;
  t.links = 2;
  const double a[2] = {0, 0}, f[2] = {0, 0};
  t.append(0.0, 0.0, a, f);
  auto message = [&](const ChainTrajectory& traj, int every) {
    try {
      head_cameras(traj, d, entry, 90.0, every, "run.csv");
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(t, 1).find("run.csv: links: the trajectory has 2 links, the design 3"), std::string::npos);
  ChainTrajectory ok;
  ok.links = 3;
  const double a3[3] = {0, 0, 0}, f3[3] = {0, 0, 0};
  ok.append(0.0, 0.0, a3, f3);
  EXPECT_NE(message(ok, 0).find("run.csv: every:"), std::string::npos);
  ChainTrajectory negative = ok;
  negative.contact_force_N[1] = -1.0;
  EXPECT_NE(message(negative, 1).find("run.csv: "), std::string::npos);
  EXPECT_EQ(message(negative, 1).find("accepted"), std::string::npos);
  ChainTrajectory empty;
  empty.links = 3;
  EXPECT_NE(message(empty, 1).find("run.csv"), std::string::npos);
  EXPECT_EQ(message(empty, 1).find("accepted"), std::string::npos);
}

}  // namespace
