#include "stages/centreline/extract_centreline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "formats/error.hpp"
#include "stages/centreline/centreline_steps.hpp"
#include "stages/common/available_cpus.hpp"

namespace endoproto {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

std::vector<BranchStatistics> branch_statistics(const Centreline& c) {
  std::vector<BranchStatistics> out;
  for (const CentrelineBranch& b : c.branches) {
    BranchStatistics s;
    s.start_node = b.start_node;
    s.end_node = b.end_node;
    s.points = b.points.size();
    if (b.points.empty()) {
      out.push_back(s);
      continue;
    }
    s.radius_min_mm = INFINITY;
    s.radius_max_mm = 0.0;
    double rsum = 0.0;
    for (std::size_t i = 0; i < b.points.size(); ++i) {
      const double r = b.points[i].radius_mm;
      rsum += r;
      s.radius_min_mm = std::min(s.radius_min_mm, r);
      s.radius_max_mm = std::max(s.radius_max_mm, r);
      if (i > 0) s.length_mm += (b.points[i].position_mm - b.points[i - 1].position_mm).norm();
    }
    s.radius_mean_mm = rsum / double(b.points.size());
    s.chord_mm = (b.points.back().position_mm - b.points.front().position_mm).norm();
    // A polyline is never shorter than its chord; rounding can make a straight one look so.
    s.tortuosity = s.chord_mm > 0.0 ? std::max(0.0, s.length_mm / s.chord_mm - 1.0) : 0.0;
    // Turning angle at each inner point over the mean length of its two segments.
    double ksum = 0.0;
    int kn = 0;
    for (std::size_t i = 1; i + 1 < b.points.size(); ++i) {
      const Eigen::Vector3d a = b.points[i].position_mm - b.points[i - 1].position_mm;
      const Eigen::Vector3d d = b.points[i + 1].position_mm - b.points[i].position_mm;
      const double la = a.norm(), ld = d.norm();
      if (!(la > 0.0 && ld > 0.0)) continue;
      const double cosang = std::clamp(a.dot(d) / (la * ld), -1.0, 1.0);
      const double k = std::acos(cosang) / (0.5 * (la + ld));
      ksum += k;
      ++kn;
      s.curvature_max_per_mm = std::max(s.curvature_max_per_mm, k);
    }
    s.curvature_mean_per_mm = kn > 0 ? ksum / kn : 0.0;
    out.push_back(s);
  }
  return out;
}

CentrelineResult extract_centreline(const DistanceGrid& grid, const CentrelineOptions& options,
                                    const SurfaceMesh* mesh) {
  using namespace centreline_steps;
  const auto t_start = Clock::now();
  auto t_step = t_start;
  CentrelineResult result;
  CentrelineReport& report = result.report;
  const std::string& where = options.where;
  auto lap = [&](const char* name) {
    report.timings_s.emplace_back(name, seconds_since(t_step));
    t_step = Clock::now();
  };

  if (!std::isfinite(options.step_mm) || !(options.step_mm > 0.0))
    fail(where, "step_mm", "must be a finite number > 0");
  if (!std::isfinite(options.min_branch_length_mm) || options.min_branch_length_mm < 0.0)
    fail(where, "min_branch_length_mm", "must be a finite number >= 0");
  // Geometry and size here; the values are checked while the lumen is built (one pass).
  grid.geometry.validate(where);
  if (static_cast<std::int64_t>(grid.distance_mm.size()) != grid.geometry.voxel_count())
    validate_distance_grid(grid, where);
  const ImageGeometry& g = grid.geometry;
  const int threads = options.threads > 0
                          ? options.threads
                          : available_cpus();

  // 1. Lumen.
  const LumenVoxels lumen = build_lumen_voxels(grid, where);
  report.grid_voxels = g.voxel_count();
  report.lumen_voxels = lumen.count();
  if (lumen.count() == 0)
    fail(where, "distance", "no voxel is inside the lumen (every distance is >= 0): nothing to trace");
  const LumenComponents comps = label_components(lumen);
  report.components = static_cast<std::int64_t>(comps.voxels.size());
  lap("lumen");

  // 2. The source and the ends.
  FoundEnds found = find_source_and_ends(grid, lumen, comps, options, mesh, threads, report);
  const DuctEnd& source = found.source;
  std::vector<EndRecord>& targets = found.targets;
  lap("paths_and_ends");

  // 3. The minimal paths to the ends, joined into a tree.
  std::vector<Path> paths = join_paths_into_tree(grid, lumen, found.paths, targets);
  lap("tree");

  // 4. Smoothed, resampled, centred lines.
  centre_paths(grid, lumen, source, targets, threads, paths);
  lap("centring");

  // 5, 6. Ends and junctions.
  std::string source_note;
  finish_path_ends(grid, source, targets, paths, source_note, report);
  build_junctions(grid, options.min_branch_length_mm, targets, paths, report);
  lap("ends_and_junctions");

  // 7. Nodes, branches, resampling and radii.
  Centreline& cl = result.centreline;
  const std::vector<Segment> segments = split_into_segments(grid, paths, targets, cl, report);
  measure_branches(grid, segments, options.step_mm, threads, cl);
  lap("resample_and_radii");

  // Report.
  CentrelineEndReport src = end_report(source, true, source_note);
  src.is_source = true;
  src.position_mm = cl.nodes[0].position_mm;
  report.ends.push_back(src);
  for (const EndRecord& t : targets) report.ends.push_back(t.rep);
  for (const CentrelineEndReport& r : found.ignored) report.ends.push_back(r);
  report.branches = branch_statistics(cl);
  report.total_s = seconds_since(t_start);
  return result;
}

}  // namespace endoproto
