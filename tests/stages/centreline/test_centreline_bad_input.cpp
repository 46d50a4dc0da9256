// Bad input to the centreline stage: a clear FormatError naming the grid, the field and the point,
// never a crash and never an endless run.
#include <gtest/gtest.h>

#include <limits>

#include "formats/error.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "tests/stages/centreline/analytic_ducts.hpp"

namespace endoproto {
namespace {

using testing::GridSpec;

testing::Tube z_tube(double x, double r) {
  return testing::make_tube([x](double t) -> Eigen::Vector3d { return {x, 0.0, t}; }, [r](double) { return r; }, -30.0,
                            30.0);
}

// Runs the stage and returns the error's message ("" when it succeeds).
std::string error_of(const DistanceGrid& g, const CentrelineOptions& o) {
  try {
    extract_centreline(g, o);
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

CentrelineOptions named(const char* where) {
  CentrelineOptions o;
  o.where = where;
  return o;
}

void expect_mentions(const std::string& message, std::initializer_list<const char*> parts) {
  ASSERT_FALSE(message.empty()) << "no error";
  for (const char* p : parts) EXPECT_NE(message.find(p), std::string::npos) << message << " lacks " << p;
}

TEST(CentrelineBadInput, GridWithNoInside) {
  GridSpec s;
  s.size = {16, 16, 16};
  const DistanceGrid g = testing::make_grid_from(s, [](const Eigen::Vector3d&) { return 1.0; });
  expect_mentions(error_of(g, named("empty.nrrd")), {"empty.nrrd: distance:", "no voxel is inside the lumen"});
}

TEST(CentrelineBadInput, NonFiniteVoxelIsNamedWithItsIndex) {
  GridSpec s;
  s.size = {16, 16, 32};
  DistanceGrid g = testing::make_grid(s, {z_tube(0.0, 2.0)});
  g.distance_mm[static_cast<std::size_t>(g.geometry.linear_index(3, 4, 5))] = std::numeric_limits<float>::quiet_NaN();
  expect_mentions(error_of(g, named("nan.nrrd")), {"nan.nrrd: voxels:", "NaN at (3, 4, 5)"});
  g.distance_mm[static_cast<std::size_t>(g.geometry.linear_index(3, 4, 5))] = -std::numeric_limits<float>::infinity();
  expect_mentions(error_of(g, named("inf.nrrd")), {"inf.nrrd: voxels:", "-inf at (3, 4, 5)"});
}

TEST(CentrelineBadInput, BufferOfTheWrongSize) {
  GridSpec s;
  s.size = {8, 8, 8};
  DistanceGrid g = testing::make_grid_from(s, [](const Eigen::Vector3d&) { return -1.0; });
  g.distance_mm.pop_back();
  expect_mentions(error_of(g, named("short.nrrd")), {"short.nrrd: voxels:"});
}

TEST(CentrelineBadInput, SourceOutsideTheLumen) {
  GridSpec s;
  s.size = {24, 24, 64};
  const DistanceGrid g = testing::make_grid(s, {z_tube(0.0, 2.0)});
  CentrelineOptions o = named("tube.nrrd");
  // A voxel centre, so the interpolated distance is the exact one: sqrt(3.25^2 + 0.25^2) - 2.
  o.source_mm = Eigen::Vector3d(3.25, 0.25, 1.25);
  expect_mentions(error_of(g, o), {"tube.nrrd: source:", "(3.250, 0.250, 1.250)", "outside the lumen", "+1.260 mm"});
  o.source_mm = Eigen::Vector3d(0.0, 0.0, 500.0);  // far beyond the grid
  expect_mentions(error_of(g, o), {"tube.nrrd: source:", "beyond the grid"});
  o.source_mm = Eigen::Vector3d(std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0);
  expect_mentions(error_of(g, o), {"tube.nrrd: source:", "not finite"});
}

TEST(CentrelineBadInput, TargetOutsideTheLumen) {
  GridSpec s;
  s.size = {24, 24, 64};
  const DistanceGrid g = testing::make_grid(s, {z_tube(0.0, 2.0)});
  CentrelineOptions o = named("tube.nrrd");
  o.targets_mm = {Eigen::Vector3d(0.0, 0.0, 10.0), Eigen::Vector3d(0.0, 3.5, -10.0)};
  expect_mentions(error_of(g, o), {"tube.nrrd: targets[1]:", "(0.000, 3.500, -10.000)", "outside the lumen"});
}

TEST(CentrelineBadInput, TargetInAnotherComponentIsUnreachable) {
  // Two parallel tubes 8 mm apart: no path joins them.
  GridSpec s;
  s.size = {40, 24, 64};
  const DistanceGrid g = testing::make_grid(s, {z_tube(-4.0, 2.0), z_tube(4.0, 2.0)});
  CentrelineOptions o = named("two.nrrd");
  o.source_mm = Eigen::Vector3d(-4.0, 0.0, -10.0);
  o.targets_mm = {Eigen::Vector3d(-4.0, 0.0, 10.0), Eigen::Vector3d(4.0, 0.0, 10.0)};
  expect_mentions(error_of(g, o), {"two.nrrd: targets[1]:", "(4.000, 0.000, 10.000)", "not reachable from the source",
                                   "disconnected"});
}

TEST(CentrelineBadInput, OtherComponentsAreIgnoredWithoutTargets) {
  GridSpec s;
  s.size = {40, 24, 64};
  const DistanceGrid g = testing::make_grid(s, {z_tube(-4.0, 2.5), z_tube(4.0, 1.5)});
  const CentrelineResult r = extract_centreline(g, named("two.nrrd"));
  // Truth: the widest opening's tube only (the other's two openings are reported, unused).
  ASSERT_EQ(r.centreline.branches.size(), 1u);
  EXPECT_NEAR(r.centreline.branches[0].points[10].position_mm.x(), -4.0, 0.25);
  int ignored = 0;
  for (const auto& e : r.report.ends) ignored += !e.used && e.note == "not connected to the source";
  EXPECT_EQ(ignored, 2);
}

TEST(CentrelineBadInput, TargetAtTheSourceIsRefused) {
  GridSpec s;
  s.size = {24, 24, 64};
  const DistanceGrid g = testing::make_grid(s, {z_tube(0.0, 2.0)});
  CentrelineOptions o = named("tube.nrrd");
  o.source_mm = Eigen::Vector3d(0.1, 0.0, 2.0);
  o.targets_mm = {*o.source_mm};
  expect_mentions(error_of(g, o), {"tube.nrrd: targets[0]:", "coincides with the source"});
}

TEST(CentrelineBadInput, OnePointPathsDoNotCrash) {
  // A target in the source's voxel (0.1 mm away) and one a voxel away: both give a short branch
  // from the source to the point, not a crash.
  GridSpec s;
  s.size = {24, 24, 64};
  const DistanceGrid g = testing::make_grid(s, {z_tube(0.0, 2.0)});
  CentrelineOptions o = named("tube.nrrd");
  o.source_mm = Eigen::Vector3d(0.0, 0.0, 2.0);
  o.targets_mm = {Eigen::Vector3d(0.1, 0.0, 2.0), Eigen::Vector3d(0.0, 0.0, 2.5)};
  const CentrelineResult r = extract_centreline(g, o);
  ASSERT_GE(r.centreline.branches.size(), 1u);
  validate_centreline(r.centreline, "result");
  for (const auto& n : r.centreline.nodes) {
    if (n.kind != NodeKind::End) continue;
    EXPECT_TRUE((n.position_mm - o.targets_mm[0]).norm() < 1e-9 || (n.position_mm - o.targets_mm[1]).norm() < 1e-9);
  }
}

TEST(CentrelineBadInput, TinyAndBlobLumensEndCleanly) {
  // A single inside voxel, a 2 x 2 x 2 grid all inside, and a closed ball: each either gives a
  // valid centreline or a FormatError on "distance", never a crash.
  std::vector<DistanceGrid> grids;
  {
    GridSpec s;
    s.size = {1, 1, 1};
    grids.push_back(testing::make_grid_from(s, [](const Eigen::Vector3d&) { return -0.5; }));
  }
  {
    GridSpec s;
    s.size = {2, 2, 2};
    grids.push_back(testing::make_grid_from(s, [](const Eigen::Vector3d&) { return -0.5; }));
  }
  {
    GridSpec s;
    s.size = {24, 24, 24};
    grids.push_back(testing::make_grid_from(s, [](const Eigen::Vector3d& x) { return x.norm() - 3.0; }));
  }
  for (const DistanceGrid& g : grids) {
    try {
      const CentrelineResult r = extract_centreline(g, named("blob.nrrd"));
      validate_centreline(r.centreline, "result");
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("blob.nrrd: distance:"), std::string::npos) << e.what();
    }
  }
}

TEST(CentrelineBadInput, InvalidOptions) {
  GridSpec s;
  s.size = {8, 8, 8};
  const DistanceGrid g = testing::make_grid_from(s, [](const Eigen::Vector3d&) { return -1.0; });
  CentrelineOptions o = named("g.nrrd");
  o.step_mm = 0.0;
  expect_mentions(error_of(g, o), {"g.nrrd: step_mm:"});
  o.step_mm = std::numeric_limits<double>::quiet_NaN();
  expect_mentions(error_of(g, o), {"g.nrrd: step_mm:"});
  o.step_mm = 0.5;
  o.min_branch_length_mm = -1.0;
  expect_mentions(error_of(g, o), {"g.nrrd: min_branch_length_mm:"});
}

TEST(CentrelineBadInput, NoisyLumenFinishesWithBoundedEnds) {
  // Heavy noise in the field (0.3 mm per voxel, 60 % of the radius): many small pockets and
  // bumps. The run ends (every search is bounded by the lumen's voxel count) and gives a valid
  // tree whose every branch was kept for a reason.
  GridSpec s;
  s.size = {32, 32, 64};
  DistanceGrid g = testing::make_grid(s, {z_tube(0.0, 2.5)});
  testing::perturb(g, 0.3, 0.2, 11);
  const CentrelineResult r = extract_centreline(g, named("noisy.nrrd"));
  validate_centreline(r.centreline, "result");
  EXPECT_GE(r.centreline.branches.size(), 1u);
  EXPECT_LT(r.report.ends.size(), 4096u);
}

}  // namespace
}  // namespace endoproto
