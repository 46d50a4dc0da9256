// The real MR angiogram: the grid devoxelised from aorta-final-levelset.mha (by endoproto-
// devoxelise, as the pipeline does) against VMTK's centreline aorta-centerline.vtp (RAS), as the
// stage's specification asks: both iliac branches found, mean distance <= 0.5 mm both ways and
// OV >= 0.95 over the reference's extent, radii within 10 % where both exist.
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

TEST(CentrelineAorta, MatchesVmtkOnTheDevoxelisedLevelSet) {
  if (!testing::have_aorta()) GTEST_SKIP() << "no " << testing::aorta_dir();
  ASSERT_TRUE(testing::fs::exists(testing::program_path("endoproto-devoxelise"))) << "endoproto-devoxelise is not built";
  const ScratchDir dir("centreline-aorta");
  const testing::RunResult dev = testing::run_program("endoproto-devoxelise",
      (testing::aorta_dir() / "aorta-final-levelset.mha").string() + " --inside below --iso 0 --mesh " +
          (dir / "aorta.vtp") + " --grid " + (dir / "aorta.nrrd"));
  ASSERT_EQ(dev.exit_code, 0) << dev.err;
  const DistanceGrid grid = read_distance_grid(dir / "aorta.nrrd");
  const SurfaceMesh mesh = read_mesh(dir / "aorta.vtp");
  CentrelineOptions options;
  options.where = "aorta.nrrd";
  const CentrelineResult r = extract_centreline(grid, options, &mesh);

  CentrelineReadOptions ras;
  ras.file_frame = Frame::RAS;
  const Centreline vmtk = read_centreline(testing::aorta_dir() / "aorta-centerline.vtp", ras);
  CentrelineMetricsOptions mo;
  mo.clip_to_reference = true;
  const CentrelineMetrics m = compare_centrelines(r.centreline, vmtk, mo);
  std::printf(
      "aorta vs VMTK: ours->VMTK mean %.3f max %.3f mm, VMTK->ours mean %.3f max %.3f mm, OV %.4f, radius "
      "error mean %.2f%% max %.2f%% bias %+.2f%%, branches %d, bifurcations %d, extract %.1f ms\n",
      m.ours_to_reference.mean_mm, m.ours_to_reference.max_mm, m.reference_to_ours.mean_mm,
      m.reference_to_ours.max_mm, m.overlap, 100 * m.radius_error_mean, 100 * m.radius_error_max,
      100 * m.radius_bias, m.branches_ours, m.bifurcations_ours, 1e3 * r.report.total_s);

  // Both iliac branches: each of VMTK's two ends has its own End of ours within two of its
  // radii (VMTK stops about a radius short of the end; we run on to it).
  ASSERT_EQ(m.ends_reference, 2);
  std::vector<int> matched;
  for (std::size_t k = 0; k < vmtk.nodes.size(); ++k) {
    if (vmtk.nodes[k].kind != NodeKind::End) continue;
    double r_end = 0.0;
    for (const auto& b : vmtk.branches)
      if (b.end_node == static_cast<int>(k)) r_end = b.points.back().radius_mm;
    int best = -1;
    double best_d = INFINITY;
    for (std::size_t j = 0; j < r.centreline.nodes.size(); ++j) {
      if (r.centreline.nodes[j].kind != NodeKind::End) continue;
      const double d = (r.centreline.nodes[j].position_mm - vmtk.nodes[k].position_mm).norm();
      if (d < best_d) {
        best_d = d;
        best = static_cast<int>(j);
      }
    }
    EXPECT_LE(best_d, 2.0 * r_end) << "VMTK end " << k;
    matched.push_back(best);
  }
  ASSERT_EQ(matched.size(), 2u);
  EXPECT_NE(matched[0], matched[1]);
  EXPECT_EQ(m.bifurcations_ours, 1);

  EXPECT_LE(m.ours_to_reference.mean_mm, 0.5);
  EXPECT_LE(m.reference_to_ours.mean_mm, 0.5);
  EXPECT_GE(m.overlap, 0.95);
  // Radii beyond a radius of VMTK's nodes (where both are maximal inscribed spheres).
  EXPECT_LE(m.radius_error_mean, 0.10);
  EXPECT_LE(m.radius_error_max, 0.10);
}

}  // namespace
}  // namespace endoproto
