// The real MR angiogram: the grid devoxelised from aorta-final-levelset.mha (by endoproto-
// devoxelise, as the pipeline does) against VMTK's centreline aorta-centerline.vtp (RAS), as the
// stage's specification asks: both iliac branches found, mean distance <= 0.5 mm both ways and
// OV >= 0.95 over the reference's extent, radii within 10 % where both exist.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "stages/centreline/metrics.hpp"
#include "stages/centreline/polyline_ops.hpp"
#include "tests/stages/centreline/cli_support.hpp"

namespace endoproto {
namespace {

using testing::ScratchDir;

// Devoxelises `input` (a file of the aorta folder) with `args` into dir; false (with a failure)
// when the program is missing or fails.
bool devoxelise(const ScratchDir& dir, const std::string& input, const std::string& args, DistanceGrid& grid,
                SurfaceMesh& mesh) {
  if (!testing::fs::exists(testing::program_path("endoproto-devoxelise"))) {
    ADD_FAILURE() << "endoproto-devoxelise is not built";
    return false;
  }
  const testing::RunResult dev = testing::run_program("endoproto-devoxelise",
      (testing::aorta_dir() / input).string() + " " + args + " --mesh " + (dir / "aorta.vtp") + " --grid " +
          (dir / "aorta.nrrd"));
  if (dev.exit_code != 0) {
    ADD_FAILURE() << dev.err;
    return false;
  }
  grid = read_distance_grid(dir / "aorta.nrrd");
  mesh = read_mesh(dir / "aorta.vtp");
  return true;
}

TEST(CentrelineAorta, MatchesVmtkOnTheDevoxelisedLevelSet) {
  if (!testing::have_aorta()) GTEST_SKIP() << "no " << testing::aorta_dir();
  const ScratchDir dir("centreline-aorta");
  DistanceGrid grid;
  SurfaceMesh mesh;
  if (!devoxelise(dir, "aorta-final-levelset.mha", "--inside below --iso 0", grid, mesh)) return;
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

// The path from the Source node to node `end` through the branches (tree order), as one polyline.
Polyline path_to(const Centreline& c, int end) {
  std::vector<int> via(c.nodes.size(), -1);  // branch reaching each node
  std::vector<int> queue{c.source_node()};
  for (std::size_t q = 0; q < queue.size(); ++q)
    for (std::size_t b = 0; b < c.branches.size(); ++b)
      if (c.branches[b].start_node == queue[q] && via[c.branches[b].end_node] < 0 && c.branches[b].end_node != queue[0]) {
        via[c.branches[b].end_node] = static_cast<int>(b);
        queue.push_back(c.branches[b].end_node);
      }
  std::vector<int> chain;
  for (int n = end; n != queue[0] && n >= 0 && via[n] >= 0; n = c.branches[via[n]].start_node) chain.push_back(via[n]);
  Polyline out;
  for (auto it = chain.rbegin(); it != chain.rend(); ++it)
    for (const CentrelinePoint& p : c.branches[*it].points)
      if (out.empty() || (p.position_mm - out.back()).norm() > 1e-9) out.push_back(p.position_mm);
  return out;
}

// Curvature along a polyline resampled every `step` mm: the turning angle between the chords
// over `step` on either side of each inner vertex, over `step` (1/mm).
std::vector<double> curvature(const Polyline& line, double step) {
  const Polyline p = resample_uniform(line, step);
  std::vector<double> k;
  for (std::size_t i = 1; i + 1 < p.size(); ++i) {
    const Eigen::Vector3d a = (p[i] - p[i - 1]).normalized(), b = (p[i + 1] - p[i]).normalized();
    k.push_back(std::acos(std::clamp(a.dot(b), -1.0, 1.0)) / step);
  }
  return k;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[std::min(v.size() - 1, static_cast<std::size_t>(q * double(v.size() - 1) + 0.5))];
}

double degrees_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

// The aorta case's own centreline (the scan devoxelised as samples/cases/aorta.mk does, the
// stage run with the case's source and targets: VMTK's source and iliac ends in LPS) must serve
// the stages that consume it as VMTK's does: as smooth, and entering along the duct's axis
// although the source lies about 1 mm off it.
TEST(CentrelineAorta, CaseCentrelineIsAsSmoothAsVmtksAndStartsAlongTheAxis) {
  if (!testing::have_aorta()) GTEST_SKIP() << "no " << testing::aorta_dir();
  const ScratchDir dir("centreline-aorta-case");
  DistanceGrid grid;
  SurfaceMesh mesh;
  if (!devoxelise(dir, "aorta.mha", "--iso 1050 --smooth 1 --seed=-218.85,-174.02,18.0", grid, mesh)) return;
  CentrelineOptions options;
  options.where = "aorta.nrrd";
  options.source_mm = Eigen::Vector3d(-222.1, -175.9, 21.7);
  options.targets_mm = {Eigen::Vector3d(-234.4, -101.3, 29.0), Eigen::Vector3d(-210.2, -103.0, 31.7)};
  const Centreline ours = extract_centreline(grid, options, &mesh).centreline;
  CentrelineReadOptions ras;
  ras.file_frame = Frame::RAS;
  const Centreline vmtk = read_centreline(testing::aorta_dir() / "aorta-centerline.vtp", ras);

  // The duct's axis at the source: VMTK's line over its first 10 mm (its principal direction).
  CentrelineBranch head;
  for (const CentrelinePoint& p : vmtk.branches[source_branch_index(vmtk)].points)
    if (p.arc_mm - vmtk.branches[source_branch_index(vmtk)].points.front().arc_mm <= 10.0) head.points.push_back(p);
  for (CentrelinePoint& p : head.points) p.radius_mm = 5.0;  // span max(2 mm, 2 radii) = 10 mm
  const Eigen::Vector3d duct_axis = branch_start_axis(head);
  ASSERT_GT(duct_axis.norm(), 0.5);

  const CentrelineBranch& first = ours.branches[source_branch_index(ours)];
  // The first millimetre's direction and the entry axis of formats (branch_start_axis).
  std::size_t k1 = 1;
  while (k1 + 1 < first.points.size() && first.points[k1].arc_mm < 1.0) ++k1;
  const double start_angle = degrees_between(first.points[k1].position_mm - first.points[0].position_mm, duct_axis);
  const double entry_angle = degrees_between(branch_start_axis(first), duct_axis);
  std::printf("aorta case: first 1 mm at %.1f deg to the duct's axis, branch_start_axis at %.1f deg\n", start_angle,
              entry_angle);

  // Per iliac end: both paths from the source, curvature every 0.5 mm over 0.5 mm chords.
  for (std::size_t k = 0; k < vmtk.nodes.size(); ++k) {
    if (vmtk.nodes[k].kind != NodeKind::End) continue;
    int best = -1;
    for (std::size_t j = 0; j < ours.nodes.size(); ++j)
      if (ours.nodes[j].kind == NodeKind::End &&
          (best < 0 || (ours.nodes[j].position_mm - vmtk.nodes[k].position_mm).norm() <
                           (ours.nodes[best].position_mm - vmtk.nodes[k].position_mm).norm()))
        best = static_cast<int>(j);
    ASSERT_GE(best, 0);
    const Polyline a = path_to(ours, best), b = path_to(vmtk, static_cast<int>(k));
    const std::vector<double> ka = curvature(a, 0.5), kb = curvature(b, 0.5);
    const double max_a = *std::max_element(ka.begin(), ka.end()), max_b = *std::max_element(kb.begin(), kb.end());
    const double p95_a = percentile(ka, 0.95), p95_b = percentile(kb, 0.95);
    // Over the first 5 mm: the hook.
    const std::vector<double> head_a(ka.begin(), ka.begin() + std::min<std::size_t>(ka.size(), 10));
    const std::vector<double> head_b(kb.begin(), kb.begin() + std::min<std::size_t>(kb.size(), 10));
    const double head_max_a = *std::max_element(head_a.begin(), head_a.end());
    const double head_max_b = *std::max_element(head_b.begin(), head_b.end());
    std::printf("aorta case, path to end %zu (%.1f mm, VMTK %.1f mm): curvature max %.3f /mm (VMTK %.3f), 95th "
                "percentile %.3f (VMTK %.3f), max over the first 5 mm %.3f (VMTK %.3f)\n",
                k, polyline_length(a), polyline_length(b), max_a, max_b, p95_a, p95_b, head_max_a, head_max_b);
    // As smooth as VMTK's on the same path: the 95th percentile within 1.5 times VMTK's, the
    // maximum within 2 times, and no hook at the start (first 5 mm within 2 times VMTK's maximum
    // there, plus 0.05 /mm: a radius of curvature no tighter than 20 mm).
    EXPECT_LE(p95_a, 1.5 * p95_b) << "end " << k;
    EXPECT_LE(max_a, 2.0 * max_b) << "end " << k;
    EXPECT_LE(head_max_a, 2.0 * head_max_b + 0.05) << "end " << k;
  }
  // One target only (VMTK's left iliac end): no fork to bridge, the path crosses the bifurcation
  // through sections two lumens wide, where the centred line folded back on itself (curvature
  // max 5.4 /mm by this measure, 95th percentile 0.51; now 1.9 and 0.29).
  {
    CentrelineOptions one = options;
    one.targets_mm = {options.targets_mm[1]};
    const Centreline left = extract_centreline(grid, one, &mesh).centreline;
    int end = -1, vend = -1;
    for (std::size_t j = 0; j < left.nodes.size(); ++j)
      if (left.nodes[j].kind == NodeKind::End) end = static_cast<int>(j);
    ASSERT_GE(end, 0);
    for (std::size_t j = 0; j < vmtk.nodes.size(); ++j)
      if (vmtk.nodes[j].kind == NodeKind::End &&
          (vend < 0 || (vmtk.nodes[j].position_mm - left.nodes[end].position_mm).norm() <
                           (vmtk.nodes[vend].position_mm - left.nodes[end].position_mm).norm()))
        vend = static_cast<int>(j);
    const std::vector<double> ka = curvature(path_to(left, end), 0.5), kb = curvature(path_to(vmtk, vend), 0.5);
    const double max_a = *std::max_element(ka.begin(), ka.end()), max_b = *std::max_element(kb.begin(), kb.end());
    std::printf("aorta case, one target (left iliac end): curvature max %.3f /mm (VMTK %.3f), 95th percentile %.3f "
                "(VMTK %.3f)\n", max_a, max_b, percentile(ka, 0.95), percentile(kb, 0.95));
    EXPECT_LE(percentile(ka, 0.95), 1.5 * percentile(kb, 0.95));
    EXPECT_LE(max_a, 2.0 * max_b);
  }
  CentrelineMetricsOptions mo;
  mo.clip_to_reference = true;
  const CentrelineMetrics m = compare_centrelines(ours, vmtk, mo);
  std::printf("aorta case vs VMTK: ours->VMTK mean %.3f mm, VMTK->ours mean %.3f mm\n", m.ours_to_reference.mean_mm,
              m.reference_to_ours.mean_mm);
  // Enters along the duct's axis: the first millimetre and the entry axis within 15 degrees of
  // VMTK's first 10 mm (the hook turned through about 90 degrees).
  EXPECT_LE(start_angle, 15.0);
  EXPECT_LE(entry_angle, 15.0);
  EXPECT_LE(m.ours_to_reference.mean_mm, 1.0);
}

}  // namespace
}  // namespace endoproto
