// Step 4 of the centreline: each path smoothed, resampled and centred (centreline_steps.hpp).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "stages/centreline/centreline_steps.hpp"
#include "stages/centreline/centring.hpp"

namespace endoproto::centreline_steps {

namespace {

// The local duct radius along the path: a running maximum of the voxel depths over about two
// typical radii (at an opening's plane or a cap the depth is only the distance to it); `typical`
// receives the median depth (at least a voxel).
std::vector<double> local_radius(const std::vector<double>& depth, double h, double& typical_out) {
  std::vector<double> sorted = depth;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double typical = std::max(sorted[sorted.size() / 2], h);
  const std::size_t reach = 3 + static_cast<std::size_t>(std::ceil(2.0 * typical / h));
  std::vector<double> local(depth.size());
  for (std::size_t i = 0; i < depth.size(); ++i) {
    double m = depth[i];
    for (std::size_t j = i >= reach ? i - reach : 0; j < std::min(depth.size(), i + reach + 1); ++j)
      m = std::max(m, depth[j]);
    local[i] = std::max(m, h);
  }
  typical_out = typical;
  return local;
}

// The path's voxel centres, its ends at the given points, and the voxels' depths.
Polyline path_points(const LumenVoxels& lumen, const ImageGeometry& g, const DuctEnd& source, const EndRecord& target,
                     Path& p, std::vector<double>& depth) {
  Polyline pts;
  for (const std::int32_t v : p.voxels) {
    pts.push_back(voxel_position(g, lumen, v));
    depth.push_back(lumen.depth_mm[v]);
  }
  if (p.parent < 0 && source.kind == EndKind::Given) {
    pts.front() = source.position_mm;
    p.fixed_first = true;
  }
  if (p.parent >= 0) p.fixed_first = true;  // the junction: placed by step 6
  if (target.end.kind == EndKind::Given) {
    pts.back() = target.end.position_mm;
    p.fixed_last = true;
  }
  return pts;
}

// Bridges the stretches where the centred points run backwards: inside a junction that one path
// crosses alone (no fork to bridge) the sections are oblique and two lumens wide, and their
// centres land up to a radius along the duct, so the centred line folds back on itself (on the
// aorta sample from the source to one iliac end, 8 mm back and forth three times). A point runs
// backwards when it lies behind the last one before it along the uncentred line's chord over
// +-span vertices, which no bend within the duct reverses. Each such stretch, grown by span / 2
// points on either side, is replaced by a cubic Hermite curve between its ends along those chords.
// Within fork_reach of a fork of the tree (`forks`) the line is left as it is: step 6 rebuilds it
// there (bridge_junction), from the centred points.
void bridge_folds(const Polyline& line, Polyline& centred, std::vector<char>& ok, int span, double tolerance,
                  double step, bool keep_last, const std::vector<Eigen::Vector3d>& forks, double fork_reach) {
  const int n = static_cast<int>(centred.size());
  if (n < 3) return;
  auto ahead = [&](int i) -> Eigen::Vector3d {
    return line[std::min(n - 1, i + span)] - line[std::max(0, i - span)];
  };
  std::vector<char> back(centred.size(), 0);
  int last = 0;
  bool folded = false;
  auto near_fork = [&](const Eigen::Vector3d& q) {
    for (const Eigen::Vector3d& f : forks)
      if ((q - f).norm() <= fork_reach) return true;
    return false;
  };
  for (int i = 1; i < n; ++i) {
    if (near_fork(line[i])) continue;
    if ((centred[i] - centred[last]).dot(ahead(i).normalized()) > -tolerance || (i == n - 1 && keep_last)) {
      last = i;
    } else {
      back[i] = 1;
      folded = true;
    }
  }
  if (!folded) return;
  Polyline out;
  std::vector<char> out_ok;
  const int grow = std::max(1, span / 2);
  for (int i = 0; i < n;) {
    int j = i;
    while (j < n && !back[j]) ++j;
    if (j == n) {
      out.insert(out.end(), centred.begin() + i, centred.end());
      out_ok.insert(out_ok.end(), ok.begin() + i, ok.end());
      break;
    }
    int k = j;
    while (k < n && back[k]) ++k;
    const int lo = std::max(i == 0 ? 0 : i, j - 1 - grow), hi = std::min(n - 1, k + grow);
    out.insert(out.end(), centred.begin() + i, centred.begin() + lo + 1);
    out_ok.insert(out_ok.end(), ok.begin() + i, ok.begin() + lo + 1);
    const Eigen::Vector3d ta = ahead(lo).normalized(), tb = ahead(hi).normalized();
    append_hermite(out, centred[lo], ta, centred[hi], tb, step);
    out_ok.resize(out.size(), 1);
    out_ok.back() = ok[hi];
    i = hi + 1;
  }
  centred = out;
  ok = out_ok;
}

// One path's centred line, every step_c, and its expected radius per point.
void centre_path(const DistanceGrid& grid, const LumenVoxels& lumen, const DuctEnd& source, const EndRecord& target,
                 const std::vector<Eigen::Vector3d>& forks, int threads, double step_c, Path& p) {
  const ImageGeometry& g = grid.geometry;
  const double h = g.spacing_mm.minCoeff();
  std::vector<double> depth;
  const Polyline pts = path_points(lumen, g, source, target, p, depth);
  double typical = h;
  const std::vector<double> local = local_radius(depth, h, typical);
  const int presmooth = std::clamp(static_cast<int>(std::lround(typical / h)), 1, 6);
  Polyline line = smooth_moving_average(pts, presmooth);
  const std::vector<double> voxel_arcs = polyline_arcs(line);
  line = resample_uniform(line, step_c);
  if ((pts.back() - pts.front()).norm() == 0.0 && pts.size() <= 2) line = {pts.front(), pts.back()};
  // Expected radius per resampled point, from the voxel it came from.
  auto scale_at = [&](const Polyline& l) {
    std::vector<double> s(l.size());
    const std::vector<double> arcs = polyline_arcs(l);
    const double total = arcs.empty() ? 0.0 : arcs.back();
    const double vtotal = voxel_arcs.empty() ? 0.0 : voxel_arcs.back();
    for (std::size_t i = 0; i < l.size(); ++i) {
      const double target_arc = total > 0.0 ? arcs[i] / total * vtotal : 0.0;
      const std::size_t k = static_cast<std::size_t>(
          std::lower_bound(voxel_arcs.begin(), voxel_arcs.end(), target_arc) - voxel_arcs.begin());
      s[i] = local[std::min(k, local.size() - 1)];
    }
    return s;
  };
  const int baseline = std::max(1, static_cast<int>(std::lround(0.5 * typical / step_c)));
  for (int pass = 0; pass < 2; ++pass) {
    const std::vector<Eigen::Vector3d> tangent = polyline_tangents(line, baseline);
    const std::vector<double> scale = scale_at(line);
    Polyline centred = line;
    const std::size_t n = line.size();
    std::vector<char> ok(n, 1);
    parallel_for(n, threads, [&](std::size_t i) {
      if ((i == 0 && p.fixed_first) || (i + 1 == n && p.fixed_last)) return;
      const CrossSection cs = centre_cross_section(grid, line[i], tangent[i], scale[i], 2);
      if (cs.ok) centred[i] = cs.centre;
      ok[i] = cs.ok;
    });
    bridge_folds(line, centred, ok, std::max(2, static_cast<int>(std::lround(2.0 * typical / step_c))),
                 0.25 * typical, step_c, p.fixed_last, forks, 3.0 * typical);
    // At an opening the last sections are cut by the border and may fail to centre: those
    // points are dropped (step 6 runs the line on to the border along its tangent).
    auto open_end = [](EndKind k) { return k == EndKind::Opening || k == EndKind::Cap; };
    if (open_end(target.end.kind)) {
      std::size_t keep = centred.size();
      while (keep > 2 && !ok[keep - 1]) --keep;
      centred.resize(keep);
    }
    if (p.parent < 0 && open_end(source.kind)) {
      std::size_t drop = 0;
      while (centred.size() - drop > 2 && !ok[drop]) ++drop;
      centred.erase(centred.begin(), centred.begin() + static_cast<std::ptrdiff_t>(drop));
    }
    // The first pass smooths away the voxel path's kinks; the last leaves the centred points as
    // they are, since a moving average would pull them to the inside of every bend.
    line = resample_uniform(pass == 0 ? smooth_moving_average(centred, 1) : centred, step_c);
    if (line.size() < 2) line.push_back(line.back());
  }
  p.line = line;
  p.scale_mm = scale_at(line);
}

}  // namespace

void centre_paths(const DistanceGrid& grid, const LumenVoxels& lumen, const DuctEnd& source,
                  const std::vector<EndRecord>& targets, int threads, std::vector<Path>& paths) {
  const double step_c = centring_step(grid.geometry);
  // Where each path meets its parent or a child: the first voxel of every child.
  std::vector<std::vector<Eigen::Vector3d>> forks(paths.size());
  for (const Path& p : paths)
    if (p.parent >= 0) {
      const Eigen::Vector3d f = voxel_position(grid.geometry, lumen, p.voxels.front());
      forks[static_cast<std::size_t>(p.parent)].push_back(f);
      forks[static_cast<std::size_t>(&p - paths.data())].push_back(f);
    }
  for (std::size_t i = 0; i < paths.size(); ++i)
    centre_path(grid, lumen, source, targets[paths[i].end], forks[i], threads, step_c, paths[i]);
}

}  // namespace endoproto::centreline_steps
