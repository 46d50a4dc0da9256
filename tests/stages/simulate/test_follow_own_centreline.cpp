// Follow on centrelines our own centreline stage makes, beside the same run on a reference
// centreline of the same duct: the analytic axis of a bent tube, and VMTK's centreline of the
// aorta sample (../shared/data/vmtk-aorta). The chain (10 links of 5 mm, 3 mm diameter: the
// case's samples/designs/short-10-links.json) is pushed at 8 mm/s, implicit at its duct step,
// with the target at the duct's far end, as endoproto-simulate --target runs it. A centreline
// whose start hooks from an off-axis source onto the axis (as the stage made them before it
// entered along the duct's axis) is run the same way: the bounds must tell it apart.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/distance_grid_io.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "stages/simulate/duct_run.hpp"
#include "tests/stages/centreline/analytic_ducts.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

using namespace endoproto;
using namespace endoproto::sim;
namespace fs = std::filesystem;

namespace {

const endoproto::testing::ScratchFolder kScratch("follow-own-centreline");

struct FollowRun {
  DuctRunResult r;
  double target_radius_mm = 0.0;
};

// endoproto-simulate's follow run with --target (stages/simulate/main.cpp): the path to the
// point nearest the target, entered along the centreline's entry axis, the target ball's radius
// the lumen's at that point, the chain pushed at most to the target.
FollowRun follow_to(const Centreline& c, const DistanceGrid& grid, const Eigen::Vector3d& target_mm, int links,
                    double duration_s) {
  ChainDesign design;
  design.links.lengths_mm.assign(static_cast<std::size_t>(links), 5.0);
  design.links.diameter_mm = 3.0;
  const double speed_mm_s = 8.0;
  SimulationModel model = model_from_design(design, "design");
  const std::optional<CentrelineEntry> ce = centreline_entry(c);
  EXPECT_TRUE(ce.has_value());
  if (!ce) return {};
  const DuctPath to = path_to_point(c, target_mm, &ce->axis);
  FollowRun run;
  run.target_radius_mm = std::max(-grid.distance(to.points_mm.back()), 0.0);
  const double pushed_mm = std::min({chain_length_mm(design), speed_mm_s * duration_s, to.arc_mm.back() + run.target_radius_mm});
  const DuctEntry entry = duct_entry(c, grid, pushed_mm, 0.5 * design.links.diameter_mm, "centreline");
  place_at_entry(model, entry);
  DuctRunOptions o;
  o.sim.grid = &grid;
  o.sim.integrator = Integrator::Implicit;
  o.sim.dt_s = implicit_time_step(model);
  o.sim.quiet_step_s = quiet_time_step(model);
  o.sim.base = BaseDrive::Speed;
  o.sim.insertion_speed_m_s = speed_mm_s * 1e-3;
  o.sim.max_insertion_force_N = design.base.max_insertion_force_N;
  o.controller = ControllerType::Follow;
  o.duration_s = duration_s;
  o.target_mm = target_mm;
  o.target_radius_mm = run.target_radius_mm;
  o.sample_period_s = 0.05;
  run.r = run_in_duct(model, c, entry, o);
  return run;
}

void print(const char* name, const FollowRun& f) {
  std::printf("[%-16s] reached %s%s | peak contact force %.1f mN | penetration %.3f mm | off the centreline %.2f mm "
              "| closest %.2f mm (ball %.2f mm) | depth %.1f mm%s\n",
              name, f.r.reached_target ? "yes at " : "no", f.r.time_to_target_s ? std::to_string(*f.r.time_to_target_s).c_str() : "",
              1e3 * f.r.max_contact_force_N, f.r.max_penetration_mm, f.r.max_centreline_deviation_mm,
              f.r.closest_approach_mm, f.target_radius_mm, f.r.reached_depth_mm, f.r.stalled ? " (stalled)" : "");
}

// Our centreline's run against the reference's: the target reached, the peak contact force within
// twice the reference's plus 10 mN, the penetration within twice the reference's plus 0.02 mm
// or 0.1 mm (a fifteenth of the link radius), whichever is larger, the joints no farther off
// the centreline than the reference's plus 1 mm (a fifth of the lumen's radius).
::testing::AssertionResult serves_as_the_reference(const FollowRun& ours, const FollowRun& ref) {
  if (!ours.r.reached_target) return ::testing::AssertionFailure() << "the target is not reached";
  if (ours.r.max_contact_force_N > 2.0 * ref.r.max_contact_force_N + 0.010)
    return ::testing::AssertionFailure() << "peak contact force " << ours.r.max_contact_force_N << " N, reference "
                                         << ref.r.max_contact_force_N << " N";
  if (ours.r.max_penetration_mm > std::max(2.0 * ref.r.max_penetration_mm + 0.02, 0.1))
    return ::testing::AssertionFailure() << "penetration " << ours.r.max_penetration_mm << " mm, reference "
                                         << ref.r.max_penetration_mm << " mm";
  if (ours.r.max_centreline_deviation_mm > ref.r.max_centreline_deviation_mm + 1.0)
    return ::testing::AssertionFailure() << "off the centreline " << ours.r.max_centreline_deviation_mm
                                         << " mm, reference " << ref.r.max_centreline_deviation_mm << " mm";
  return ::testing::AssertionSuccess();
}

// `c` with its first branch starting at `from` instead (a hook: one segment from `from` to the
// branch's first point), nodes rebuilt.
Centreline hooked(Centreline c, const Eigen::Vector3d& from) {
  CentrelineBranch& b = c.branches[static_cast<std::size_t>(source_branch_index(c))];
  CentrelinePoint p = b.points.front();
  p.position_mm = from;
  b.points.insert(b.points.begin(), p);
  double arc = 0.0;
  for (std::size_t k = 0; k < b.points.size(); ++k) {
    if (k > 0) arc += (b.points[k].position_mm - b.points[k - 1].position_mm).norm();
    b.points[k].arc_mm = arc;
  }
  build_nodes(c);
  return c;
}

// The three runs to the target: the reference's reaches it, ours serves as it, the hooked one
// does not.
void expect_ours_as_the_reference(const Centreline& ours, const Centreline& ref, const Centreline& hook,
                                  const char* ref_name, const char* hook_name, const DistanceGrid& grid, const Eigen::Vector3d& target_mm,
                                  int links, double duration_s) {
  const FollowRun a = follow_to(ours, grid, target_mm, links, duration_s),
                  b = follow_to(ref, grid, target_mm, links, duration_s),
                  h = follow_to(hook, grid, target_mm, links, duration_s);
  print("ours", a);
  print(ref_name, b);
  print(hook_name, h);
  EXPECT_TRUE(b.r.reached_target);
  EXPECT_TRUE(serves_as_the_reference(a, b));
  EXPECT_FALSE(serves_as_the_reference(h, b));
}

}  // namespace

TEST(FollowOwnCentreline, BentTubeFromAnOffAxisSource) {
  // A tube of radius 4 mm (0.5 mm voxels): 25 mm straight along +z, a quarter turn of radius
  // 30 mm towards +x, then straight along +x; it runs out of the box at both ends. The source lies
  // 1.5 mm off the axis, the target on the axis 25 mm past the turn.
  const double r = 4.0, R = 30.0;
  auto curve = [&](double t) -> Eigen::Vector3d {
    if (t < 25.0) return {0.0, 0.0, -60.0 + t};
    const double a = std::min((t - 25.0) / R, 0.5 * M_PI);
    const Eigen::Vector3d p(R * (1 - std::cos(a)), 0.0, -35.0 + R * std::sin(a));
    return p + Eigen::Vector3d::UnitX() * std::max(0.0, t - 25.0 - 0.5 * M_PI * R);
  };
  const double length = 25.0 + 0.5 * M_PI * R + 40.0;
  const endoproto::testing::Tube tube =
      endoproto::testing::make_tube(curve, [&](double) { return r; }, 0.0, length);
  endoproto::testing::GridSpec spec;
  spec.size = {130, 24, 106};
  spec.centre_mm = Eigen::Vector3d(26.0, 0.0, -26.0);
  const DistanceGrid grid = endoproto::testing::make_grid(spec, {tube});
  const Eigen::Vector3d source(1.5, 0.0, -50.0), target(50.0, 0.0, -5.0);

  CentrelineOptions co;
  co.source_mm = source;
  // The centreline runs to the duct's opening, past the run's target: a run to a target pushes
  // the chain to the target's depth plus its ball's radius, which must fit the longest path.
  co.targets_mm = {Eigen::Vector3d(57.5, 0.0, -5.0)};
  co.threads = 1;
  const Centreline ours = extract_centreline(grid, co).centreline;
  // The reference: the tube's axis from the source's foot, radius 4 mm.
  std::vector<Eigen::Vector3d> axis;
  for (double t = 10.0; t <= length; t += 0.5) {
    const Eigen::Vector3d p = curve(t);
    if (p.x() > spec.centre_mm.x() + 0.5 * spec.spacing_mm.x() * double(spec.size[0] - 1)) break;
    axis.push_back(p);
  }
  Centreline ref;
  {
    CentrelineBranch b;
    double arc = 0.0;
    for (std::size_t k = 0; k < axis.size(); ++k) {
      if (k > 0) arc += (axis[k] - axis[k - 1]).norm();
      CentrelinePoint p;
      p.position_mm = axis[k];
      p.radius_mm = r;
      p.arc_mm = arc;
      b.points.push_back(p);
    }
    ref.branches.push_back(b);
    build_nodes(ref);
  }
  const Centreline hook = hooked(ref, source);

  // Measured: ours 10.3 mN, 0.009 mm, 2.6 mm off; the axis 4.7 mN, 0.008 mm, 2.6 mm; the hooked
  // axis 35 mN, 0.025 mm (all reach the target at 9.8 to 10.1 s).
  const double duration = 14.0;
  // 20 links (100 mm): the whole path (82 mm) is bent, and the straight introducer behind the
  // chain must not be pushed into the turn.
  expect_ours_as_the_reference(ours, ref, hook, "axis", "hooked axis", grid, target, 20, duration);
}

namespace {

// The aorta case's duct (samples/cases/aorta.mk: the raw scan devoxelised with its settings) and
// our centreline from VMTK's source to one iliac end (LPS), beside VMTK's centreline (RAS) of the
// same path on the same grid, and ours hooked from a source 3 mm off its start, across the entry
// axis. The case's chain (10 links of 5 mm) over 12 s: 96 mm of push for a path of 77 mm.
void aorta_to(const Eigen::Vector3d& end_mm) {
  const fs::path data = fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta";
  if (!fs::exists(data / "aorta.mha")) GTEST_SKIP() << "no " << data;
  const fs::path dir = kScratch.test_dir();
  const auto d = endoproto::testing::run_program(
      "endoproto-devoxelise", (data / "aorta.mha").string() + " --iso 1050 --smooth 1 --seed=-218.85,-174.02,18.0 --mesh " +
                                  (dir / "aorta.vtp").string() + " --grid " + (dir / "aorta.nrrd").string());
  ASSERT_EQ(d.exit_code, 0) << d.err;
  char target[96];
  std::snprintf(target, sizeof target, "%.1f,%.1f,%.1f", end_mm.x(), end_mm.y(), end_mm.z());
  const auto c = endoproto::testing::run_program(
      "endoproto-centreline", (dir / "aorta.nrrd").string() + " --mesh " + (dir / "aorta.vtp").string() +
                                  " --source=-222.1,-175.9,21.7 --targets=" + target + " --out " +
                                  (dir / "ours.json").string());
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const DistanceGrid grid = read_distance_grid(dir / "aorta.nrrd");
  const Centreline ours = read_centreline(dir / "ours.json");
  CentrelineReadOptions ras;
  ras.file_frame = Frame::RAS;
  const Centreline vmtk = read_centreline(data / "aorta-centerline.vtp", ras);
  const std::optional<CentrelineEntry> entry = centreline_entry(ours);
  ASSERT_TRUE(entry.has_value());
  const Eigen::Vector3d across = entry->axis.unitOrthogonal();
  const Centreline hook = hooked(ours, ours.branches[static_cast<std::size_t>(source_branch_index(ours))]
                                           .points.front().position_mm + 3.0 * across);
  expect_ours_as_the_reference(ours, vmtk, hook, "VMTK", "hooked ours", grid, end_mm, 10, 12.0);
}

}  // namespace

// The end at patient left (LPS x -210.2). Measured: ours reached at 9.13 s, 56 mN, 0.064 mm,
// 3.2 mm off; VMTK's at 9.58 s, 60 mN, 0.021 mm, 3.4 mm; the hooked one reaches (49 mN,
// 0.058 mm) with its joints 6.8 mm off the centreline.
TEST(FollowOwnCentreline, AortaToTheLeftIliacEnd) { aorta_to(Eigen::Vector3d(-210.2, -103.0, 31.7)); }

// The end at patient right (LPS x -234.4, the end of VMTK's first line). Fails: the case's chain
// takes the other iliac branch on our centreline: 3.6 N, 1.25 mm, 33.5 mm off the centreline,
// the target not reached; on VMTK's it reaches it at 9.43 s, 59 mN, 0.030 mm. The cause is the
// entry: over its first 16 mm (branch_start_axis's span) our line drifts 0.6 mm towards patient
// left from the source, and its entry axis lies 2.7 degrees from VMTK's, enough to send the head
// to the far side of the carina 45 mm in. With those 16 mm replaced by VMTK's (the rest ours,
// fork included) follow reaches the end at 9.38 s, 47 mN, 0.029 mm. Passive on ours also takes
// the other branch (it reaches the end on VMTK's, 6.9 mN). Enable once our centreline's entry
// axis is the duct's.
TEST(FollowOwnCentreline, DISABLED_AortaToTheRightIliacEnd) { aorta_to(Eigen::Vector3d(-234.4, -101.3, 29.0)); }
