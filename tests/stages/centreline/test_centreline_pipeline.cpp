// The pipeline's phantoms, end to end: endoproto-phantom (MRI-like volume and exact truth),
// endoproto-devoxelise (mesh with caps, distance grid), then the centreline stage, against the
// phantom's truth, with and without noise. Targets (h = 0.5 mm): beyond one radius of the ends
// and the bifurcation, mean distance <= 0.25 h and max <= 1 h both ways; OV >= 0.99; mean radius
// error <= 5 % (and <= 10 % at every point beyond two radii); exact branch count.
#include <gtest/gtest.h>

#include <cstdio>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "stages/centreline/metrics.hpp"
#include "tests/stages/centreline/cli_support.hpp"

namespace endoproto {
namespace {

using testing::ScratchDir;

struct Case {
  const char* name;
  const char* id;  // for the test's name
  const char* phantom_args;
  int branches;
};

void check_case(const Case& c, double noise) {
  ASSERT_TRUE(testing::fs::exists(testing::program_path("endoproto-phantom"))) << "endoproto-phantom is not built";
  ASSERT_TRUE(testing::fs::exists(testing::program_path("endoproto-devoxelise"))) << "endoproto-devoxelise is not built";
  const ScratchDir dir("centreline-pipeline");
  const testing::RunResult ph = testing::run_program("endoproto-phantom",
                                       std::string(c.phantom_args) + " --size 96,96,128 --spacing 0.5 --bias 0.1 --seed 5 --noise " +
                                           std::to_string(noise) + " --out " + (dir / "volume.mha") + " --truth " + (dir / "truth"));
  ASSERT_EQ(ph.exit_code, 0) << ph.err;
  // Lumen 1000, background 100 (the phantom's defaults): the wall is at the 550 level.
  const testing::RunResult dev = testing::run_program("endoproto-devoxelise",
                                        (dir / "volume.mha") + " --iso 550 --mesh " + (dir / "mesh.vtp") + " --grid " + (dir / "grid.nrrd"));
  ASSERT_EQ(dev.exit_code, 0) << dev.err;
  const DistanceGrid grid = read_distance_grid(dir / "grid.nrrd");
  const SurfaceMesh mesh = read_mesh(dir / "mesh.vtp");
  const Centreline truth = read_centreline(dir / "truth.vtp");
  const CentrelineResult r = extract_centreline(grid, {}, &mesh);

  const double h = 0.5;
  const CentrelineMetrics m = compare_centrelines(r.centreline, truth);
  CentrelineMetricsOptions two;
  two.node_exclusion_radii = 2.0;
  const CentrelineMetrics m2 = compare_centrelines(r.centreline, truth, two);
  std::printf(
      "[%s noise %.0f] branches %d (truth %d) | core mean %.3f/%.3f h max %.3f/%.3f h | OV %.4f | radius err "
      "mean %.2f%% max %.2f%% (beyond 2 radii %.2f%%) | extract %.1f ms\n",
      c.name, noise, m.branches_ours, m.branches_reference, m.ours_to_reference_core.mean_mm / h,
      m.reference_to_ours_core.mean_mm / h, m.ours_to_reference_core.max_mm / h, m.reference_to_ours_core.max_mm / h,
      m.overlap, 100 * m.radius_error_mean, 100 * m.radius_error_max, 100 * m2.radius_error_max, 1e3 * r.report.total_s);
  EXPECT_EQ(m.branches_ours, c.branches);
  EXPECT_EQ(m.branches_ours, m.branches_reference);
  EXPECT_EQ(m.bifurcations_ours, m.bifurcations_reference);
  EXPECT_LE(m.ours_to_reference_core.mean_mm, 0.25 * h);
  EXPECT_LE(m.reference_to_ours_core.mean_mm, 0.25 * h);
  EXPECT_LE(m.ours_to_reference_core.max_mm, 1.0 * h);
  EXPECT_LE(m.reference_to_ours_core.max_mm, 1.0 * h);
  EXPECT_GE(m.overlap, 0.99);
  EXPECT_LE(m.radius_error_mean, 0.05);
  EXPECT_LE(m2.radius_error_max, 0.10);
}

// Radii 2 to 9 voxels (1 to 4.5 mm).
const Case kCases[] = {
    {"s-tube", "STube", "--shape s-tube --radius 2", 1},
    {"helix", "Helix", "--shape helix --radius 1", 1},
    {"taper", "Taper", "--shape taper --radius 4.5 --radius2 1.5", 1},
    {"y-bifurcation", "YBifurcation", "--shape y-bifurcation --radius 2.5 --radius2 2 --radius3 1.5", 3},
};

class CentrelinePipeline : public ::testing::TestWithParam<std::tuple<int, double>> {};

TEST_P(CentrelinePipeline, PhantomDevoxeliseCentrelineAgainstTruth) {
  check_case(kCases[std::get<0>(GetParam())], std::get<1>(GetParam()));
}

INSTANTIATE_TEST_SUITE_P(Phantoms, CentrelinePipeline,
                         ::testing::Combine(::testing::Range(0, 4), ::testing::Values(0.0, 40.0)),
                         [](const auto& info) {
                           return std::string(kCases[std::get<0>(info.param)].id) +
                                  (std::get<1>(info.param) > 0.0 ? "Noisy" : "Clean");
                         });

}  // namespace
}  // namespace endoproto
