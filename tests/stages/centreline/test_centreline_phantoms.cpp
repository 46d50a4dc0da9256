// Accuracy of the centreline stage on analytic ducts (truth: the generating curves and radii,
// tests/stages/centreline/analytic_ducts.hpp). Targets of the stage's specification, with h the
// smallest voxel spacing: mean distance <= 0.25 h and max <= 1 h both ways beyond one radius of a
// bifurcation or an end, overlap OV >= 0.99, radius error <= 5 %, exact branch count.
#include <gtest/gtest.h>

#include <cstdio>
#include <numbers>

#include "stages/centreline/extract_centreline.hpp"
#include "stages/centreline/metrics.hpp"
#include "tests/stages/centreline/analytic_ducts.hpp"

namespace endoproto {
namespace {

using testing::GridSpec;
using testing::Tube;

struct Expectation {
  int branches = 1;
  int bifurcations = 0;
  double mean_voxels = 0.25;   // core mean distance, both ways, in units of h
  double max_voxels = 1.0;     // core max distance, both ways
  double overlap = 0.99;
  double radius_error = 0.05;  // mean relative
  double radius_error_max = 0.10;
  double length_error_voxels = 2.0;  // per end, source -> end path length
};

CentrelineMetrics check(const char* name, const CentrelineResult& r, const Centreline& truth, double h,
                        const Expectation& e) {
  CentrelineMetricsOptions mo;
  mo.node_exclusion_radii = 1.0;
  const CentrelineMetrics m = compare_centrelines(r.centreline, truth, mo);
  std::printf(
      "[%s] branches %d (truth %d), bifurcations %d | core mean %.3f/%.3f h, max %.3f/%.3f h | all "
      "mean %.3f/%.3f h, max %.2f/%.2f h | OV %.4f | radius err mean %.2f%% max %.2f%% bias %+.2f%% | "
      "length err max %.3f mm | %.1f ms\n",
      name, m.branches_ours, m.branches_reference, m.bifurcations_ours, m.ours_to_reference_core.mean_mm / h,
      m.reference_to_ours_core.mean_mm / h, m.ours_to_reference_core.max_mm / h, m.reference_to_ours_core.max_mm / h,
      m.ours_to_reference.mean_mm / h, m.reference_to_ours.mean_mm / h, m.ours_to_reference.max_mm / h,
      m.reference_to_ours.max_mm / h, m.overlap, 100 * m.radius_error_mean, 100 * m.radius_error_max,
      100 * m.radius_bias, m.length_error_max_mm, 1e3 * r.report.total_s);
  EXPECT_EQ(m.branches_ours, e.branches) << name;
  EXPECT_EQ(m.bifurcations_ours, e.bifurcations) << name;
  EXPECT_LE(m.ours_to_reference_core.mean_mm, e.mean_voxels * h) << name;
  EXPECT_LE(m.reference_to_ours_core.mean_mm, e.mean_voxels * h) << name;
  EXPECT_LE(m.ours_to_reference_core.max_mm, e.max_voxels * h) << name;
  EXPECT_LE(m.reference_to_ours_core.max_mm, e.max_voxels * h) << name;
  EXPECT_GE(m.overlap, e.overlap) << name;
  EXPECT_LE(m.radius_error_mean, e.radius_error) << name;
  EXPECT_LE(m.radius_error_max, e.radius_error_max) << name;
  EXPECT_LE(m.length_error_max_mm, e.length_error_voxels * h) << name;
  EXPECT_EQ(m.end_lengths.size(), static_cast<std::size_t>(m.ends_reference)) << name;
  return m;
}

TEST(CentrelinePhantoms, StraightObliqueTubeRadius2Voxels) {
  GridSpec s;
  s.size = {40, 40, 80};
  const Tube tube = testing::straight_tube({0.3, -0.2, 0.0}, {0.15, 0.1, 1.0}, 40.0, 1.0, 1.0);
  const DistanceGrid grid = testing::make_grid(s, {tube});
  const CentrelineResult r = extract_centreline(grid);
  check("straight r=2vox", r, testing::truth_single(testing::clip_to_box(tube, grid.geometry)), 0.5, {});
}

TEST(CentrelinePhantoms, StraightObliqueTubeRadius10Voxels) {
  GridSpec s;
  s.size = {64, 64, 96};
  const Tube tube = testing::straight_tube({0.3, -0.2, 0.0}, {0.1, 0.15, 1.0}, 40.0, 5.0, 5.0);
  const DistanceGrid grid = testing::make_grid(s, {tube});
  const CentrelineResult r = extract_centreline(grid);
  check("straight r=10vox", r, testing::truth_single(testing::clip_to_box(tube, grid.geometry)), 0.5, {});
}


void print_timings(const CentrelineReport& r) {
  std::printf("   timings:");
  for (const auto& [n, t] : r.timings_s) std::printf(" %s %.1f ms", n.c_str(), 1e3 * t);
  std::printf(" | lumen %lld voxels, ends %zu, pruned %d\n", static_cast<long long>(r.lumen_voxels), r.ends.size(), r.pruned_branches);
  for (const auto& e : r.ends)
    std::printf("   end %s%s at (%.2f %.2f %.2f) r %.2f %s %s\n", end_kind_name(e.kind), e.is_source ? " (source)" : "",
                e.position_mm.x(), e.position_mm.y(), e.position_mm.z(), e.radius_mm, e.used ? "used" : "unused", e.note.c_str());
}

TEST(CentrelinePhantoms, SCurveRadius4Voxels) {
  GridSpec s;
  s.size = {72, 40, 128};
  const Tube tube = testing::s_curve(12.0, 0.8, 30.0, 2.0);
  const DistanceGrid grid = testing::make_grid(s, {tube});
  const CentrelineResult r = extract_centreline(grid);
  print_timings(r.report);
  check("s-curve r=4vox", r, testing::truth_single(testing::clip_to_box(tube, grid.geometry)), 0.5, {});
}

TEST(CentrelinePhantoms, HelixWithBlindEnds) {
  // Helix radius 5 mm, pitch 12 mm, 1.6 turns, tube radius 1.5 mm (3 voxels), closed by round caps
  // inside the grid: no opening, both ends are blind tips and the truth ends at the caps' centres.
  GridSpec s;
  s.size = {64, 64, 64};
  const double R = 5.0, pitch = 12.0, turns = 1.6;
  const Tube tube = testing::make_tube(
      [&](double t) -> Eigen::Vector3d {
        return {R * std::cos(t), R * std::sin(t), pitch * t / (2.0 * std::numbers::pi) - 0.5 * pitch * turns};
      },
      [](double) { return 1.5; }, 0.0, 2.0 * std::numbers::pi * turns);
  const DistanceGrid grid = testing::make_grid(s, {tube});
  const CentrelineResult r = extract_centreline(grid);
  print_timings(r.report);
  check("helix r=3vox blind", r, testing::truth_single(tube), 0.5, {});
}

TEST(CentrelinePhantoms, TaperingTube9To3Voxels) {
  GridSpec s;
  s.size = {56, 56, 100};
  // A gentle arc (radius 60 mm) in the y-z plane, radius 4.5 mm -> 1.5 mm over its length.
  const double rho = 60.0;
  const Tube tube = testing::make_tube(
      [&](double t) -> Eigen::Vector3d { return {0.0, rho * (1.0 - std::cos(t)) - 2.0, rho * std::sin(t)}; },
      [&](double t) { return 4.5 - 3.0 * (t + 0.45) / 0.9; }, -0.45, 0.45);
  const DistanceGrid grid = testing::make_grid(s, {tube});
  const CentrelineResult r = extract_centreline(grid);
  print_timings(r.report);
  check("taper 9->3 vox", r, testing::truth_single(testing::clip_to_box(tube, grid.geometry)), 0.5, {});
}

Tube y_branch(const Eigen::Vector3d& from, double angle, double length, double r) {
  const Eigen::Vector3d d(std::sin(angle), 0.0, std::cos(angle));
  return testing::make_tube([&](double t) -> Eigen::Vector3d { return from + t * d; }, [&](double) { return r; }, 0.0,
                            length);
}

// Trunk radius 2.5 mm along +z to the bifurcation at the origin, branches of 2 and 1.5 mm at
// -35 and +40 degrees, all leaving the grid.
struct YDuct {
  std::vector<Tube> tubes;
  Centreline truth;
};
YDuct make_y(const DistanceGrid& grid_for_clip, double r0, double r1, double r2) {
  YDuct y;
  const Tube trunk = testing::make_tube([](double t) -> Eigen::Vector3d { return {0.0, 0.0, t}; },
                                        [&](double) { return r0; }, -60.0, 0.0);
  const Tube left = y_branch({0, 0, 0}, -35.0 * std::numbers::pi / 180.0, 60.0, r1);
  const Tube right = y_branch({0, 0, 0}, 40.0 * std::numbers::pi / 180.0, 60.0, r2);
  y.tubes = {trunk, left, right};
  y.truth = testing::truth_y(testing::clip_to_box(trunk, grid_for_clip.geometry),
                             testing::clip_to_box(left, grid_for_clip.geometry),
                             testing::clip_to_box(right, grid_for_clip.geometry));
  return y;
}

TEST(CentrelinePhantoms, YBifurcationUnequalRadii) {
  GridSpec s;
  s.size = {96, 40, 112};
  s.centre_mm = {0.0, 0.0, 2.0};
  DistanceGrid grid;
  grid.geometry = testing::make_geometry(s);
  const YDuct y = make_y(grid, 2.5, 2.0, 1.5);
  grid = testing::make_grid(s, y.tubes);
  const CentrelineResult r = extract_centreline(grid);
  print_timings(r.report);
  Expectation e;
  e.branches = 3;
  e.bifurcations = 1;
  check("Y 5/4/3 vox", r, y.truth, 0.5, e);
}

TEST(CentrelinePhantoms, YBifurcationAnisotropicTurnedGrid) {
  // Anisotropic voxels and an LPI-like direction matrix (axes i and j reversed), as in the real
  // scan: the stage must work in world space throughout.
  GridSpec s;
  s.size = {96, 40, 70};
  s.spacing_mm = {0.5, 0.5, 0.8};
  s.centre_mm = {0.0, 0.0, 2.0};
  s.direction = Eigen::Vector3d(-1.0, -1.0, 1.0).asDiagonal();
  DistanceGrid grid;
  grid.geometry = testing::make_geometry(s);
  const YDuct y = make_y(grid, 2.5, 2.0, 1.5);
  grid = testing::make_grid(s, y.tubes);
  const CentrelineResult r = extract_centreline(grid);
  print_timings(r.report);
  Expectation e;
  e.branches = 3;
  e.bifurcations = 1;
  check("Y aniso 0.5x0.5x0.8", r, y.truth, 0.5, e);
}

TEST(CentrelinePhantoms, SCurveAnisotropicWithNoise) {
  GridSpec s;
  s.size = {72, 40, 80};
  s.spacing_mm = {0.5, 0.5, 0.8};
  const Tube tube = testing::s_curve(12.0, 0.8, 30.0, 2.0);
  DistanceGrid grid = testing::make_grid(s, {tube});
  testing::perturb(grid, 0.05, 0.05, 7);
  const CentrelineResult r = extract_centreline(grid);
  print_timings(r.report);
  check("s-curve aniso noise", r, testing::truth_single(testing::clip_to_box(tube, grid.geometry)), 0.5, {});
}

}  // namespace
}  // namespace endoproto
