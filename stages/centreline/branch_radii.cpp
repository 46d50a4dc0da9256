// Step 7 of the centreline: nodes, branches, resampling and radii (centreline_steps.hpp).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "stages/centreline/centreline_steps.hpp"
#include "stages/centreline/centring.hpp"

namespace endoproto::centreline_steps {

namespace {

// Replaces every radius that is not finite and > 0 (a probe outside the lumen, a crop plane with
// no wall hit) by linear interpolation between the nearest valid ones along the line, or the
// nearest one beyond the last; with none valid, half a voxel (the thinnest lumen a grid shows).
void fill_invalid_radii(std::vector<double>& radius, const std::vector<double>& arcs, double h) {
  auto valid = [](double r) { return std::isfinite(r) && r > 0.0; };
  const int n = static_cast<int>(radius.size());
  int prev = -1;
  for (int i = 0; i < n; ++i) {
    if (valid(radius[i])) {
      prev = i;
      continue;
    }
    int next = i + 1;
    while (next < n && !valid(radius[next])) ++next;
    for (int k = i; k < next; ++k) {
      if (prev >= 0 && next < n) {
        const double len = arcs[next] - arcs[prev];
        const double f = len > 0.0 ? (arcs[k] - arcs[prev]) / len : 0.5;
        radius[k] = radius[prev] + f * (radius[next] - radius[prev]);
      } else {
        radius[k] = prev >= 0 ? radius[prev] : next < n ? radius[next] : 0.5 * h;
      }
    }
    i = next - 1;
  }
}

// Splits `line` at the sorted arcs (strictly inside (0, length)).
std::vector<Polyline> split_at_arcs(const Polyline& line, const std::vector<double>& cuts) {
  std::vector<Polyline> pieces;
  const std::vector<double> arcs = polyline_arcs(line);
  Polyline cur{line.front()};
  std::size_t next = 0;
  for (std::size_t i = 1; i < line.size(); ++i) {
    while (next < cuts.size() && cuts[next] <= arcs[i]) {
      const Eigen::Vector3d p = point_at_arc(line, arcs, cuts[next]);
      if ((p - cur.back()).norm() > 0.0 || cur.size() == 1) cur.push_back(p);
      if (cur.size() < 2) cur.push_back(p);
      pieces.push_back(cur);
      cur = {p};
      ++next;
    }
    if ((line[i] - cur.back()).norm() > 0.0) cur.push_back(line[i]);
  }
  if (cur.size() < 2) cur.push_back(cur.back());
  pieces.push_back(cur);
  return pieces;
}

// One segment's output points: resampled at step_mm, radii from probes every voxel.
std::vector<CentrelinePoint> measure_segment(const DistanceGrid& grid, const Segment& segment, const Centreline& cl,
                                             double step_mm, int threads) {
  const double h = grid.geometry.spacing_mm.minCoeff();
  Polyline line = resample_uniform(segment.line, step_mm);
  line.front() = cl.nodes[segment.start].position_mm;
  line.back() = cl.nodes[segment.end].position_mm;
  // Radii are measured every voxel along the segment (the sphere changes over a radius, not a
  // voxel), whatever the output step, and interpolated linearly in between.
  Polyline probe = resample_uniform(segment.line, h);
  probe.front() = line.front();
  probe.back() = line.back();
  const std::vector<Eigen::Vector3d> tangent = polyline_tangents(probe, 1);
  std::vector<double> radius(probe.size()), depths(probe.size());
  for (std::size_t i = 0; i < probe.size(); ++i)
    depths[i] = -grid.distance(probe[i], GridInterpolation::CatmullRom);
  parallel_for(probe.size(), threads, [&](std::size_t i) {
    const double depth = depths[i];
    // The rays' reach follows the duct's radius nearby: at an opening's plane the depth is
    // only the distance to the plane.
    double scale = std::max(depth, h);
    const std::size_t span = 2 + static_cast<std::size_t>(std::ceil(2.0 * scale / h));
    for (std::size_t j = i >= span ? i - span : 0; j < std::min(probe.size(), i + span + 1); ++j)
      scale = std::max(scale, depths[j]);
    // Near an opening, cap or crop plane, that plane is no wall of the duct: the sphere is
    // measured on the duct's side only.
    int side = 0;
    if (segment.flat_end && (probe.back() - probe[i]).norm() <= 2.0 * std::max(depth, h) + h) side = +1;
    if (segment.flat_start && (probe.front() - probe[i]).norm() <= 2.0 * std::max(depth, h) + h) side = -1;
    radius[i] = inscribed_radius(grid, probe[i], tangent[i], scale, side);
  });
  // On the plane of an opening, cap or crop the normal plane, tilted by the line's last
  // wiggle, would meet that plane: the radius there is the one a voxel in.
  for (const bool at_end : {false, true}) {
    if (!(at_end ? segment.flat_end : segment.flat_start) || probe.size() < 2) continue;
    const Eigen::Vector3d tip = at_end ? probe.back() : probe.front();
    const int n = static_cast<int>(probe.size());
    int inner = at_end ? n - 1 : 0;
    const int dir = at_end ? -1 : 1;
    while (inner + dir >= 0 && inner + dir < n && (probe[inner] - tip).norm() < h) inner += dir;
    for (int i = at_end ? n - 1 : 0; i != inner; i += dir) radius[i] = radius[inner];
  }
  const std::vector<double> probe_arcs = polyline_arcs(probe), line_arcs = polyline_arcs(line);
  fill_invalid_radii(radius, probe_arcs, h);
  const double scale = probe_arcs.back() > 0.0 ? probe_arcs.back() / std::max(line_arcs.back(), 1e-300) : 0.0;
  std::vector<CentrelinePoint> pts;
  pts.resize(line.size());
  for (std::size_t i = 0; i < line.size(); ++i) {
    pts[i].position_mm = line[i];
    const double a = line_arcs[i] * scale;
    const std::size_t k = std::min<std::size_t>(
        probe.size() - 1, static_cast<std::size_t>(std::upper_bound(probe_arcs.begin(), probe_arcs.end(), a) - probe_arcs.begin()));
    if (k == 0) {
      pts[i].radius_mm = radius[0];
      continue;
    }
    const double len = probe_arcs[k] - probe_arcs[k - 1];
    const double f = len > 0.0 ? std::clamp((a - probe_arcs[k - 1]) / len, 0.0, 1.0) : 0.0;
    pts[i].radius_mm = radius[k - 1] + f * (radius[k] - radius[k - 1]);
  }
  return pts;
}

}  // namespace

std::vector<Segment> split_into_segments(const DistanceGrid& grid, std::vector<Path>& paths,
                                         std::vector<EndRecord>& targets, Centreline& cl, CentrelineReport& report) {
  const double h = grid.geometry.spacing_mm.minCoeff();
  cl.nodes.push_back({paths[0].line.front(), NodeKind::Source});
  std::vector<int> start_node(paths.size(), -1);
  start_node[0] = 0;
  std::vector<Segment> segments;
  const double snap = 0.5 * h;
  for (std::size_t pi = 0; pi < paths.size(); ++pi) {
    Path& p = paths[pi];
    if (p.dropped) continue;
    if (start_node[pi] < 0) {
      // Its parent was dropped after it joined (a parent that ran along an earlier branch).
      p.dropped = true;
      targets[p.end].rep.used = false;
      targets[p.end].rep.note = "its parent branch was pruned";
      ++report.pruned_branches;
      continue;
    }
    p.line.front() = cl.nodes[start_node[pi]].position_mm;
    const double length = polyline_length(p.line);
    // Children's junctions along this path, merged when closer than `snap`.
    std::vector<std::pair<double, std::size_t>> joins;
    const std::vector<double> parent_arcs = polyline_arcs(p.line);
    for (std::size_t c = pi + 1; c < paths.size(); ++c) {
      if (paths[c].dropped || paths[c].parent != static_cast<int>(pi)) continue;
      const PolylineProjection j = project_on_polyline(p.line, paths[c].join_point);
      const double seg = p.line.size() > 1 ? parent_arcs[j.segment + 1] - parent_arcs[j.segment] : 0.0;
      joins.emplace_back(parent_arcs[j.segment] + j.t * seg, c);
    }
    std::sort(joins.begin(), joins.end());
    std::vector<double> cuts;
    std::vector<std::vector<std::size_t>> at_cut;
    std::vector<std::size_t> at_start, at_end;
    for (const auto& [arc, c] : joins) {
      if (arc <= snap) at_start.push_back(c);
      else if (arc >= length - snap) at_end.push_back(c);
      else if (!cuts.empty() && arc - cuts.back() <= snap) at_cut.back().push_back(c);
      else {
        cuts.push_back(arc);
        at_cut.push_back({c});
      }
    }
    const std::vector<Polyline> pieces = split_at_arcs(p.line, cuts);
    int node = start_node[pi];
    for (const std::size_t c : at_start) start_node[c] = node;
    for (std::size_t k = 0; k < pieces.size(); ++k) {
      int next;
      if (k + 1 < pieces.size()) {
        next = static_cast<int>(cl.nodes.size());
        cl.nodes.push_back({pieces[k].back(), NodeKind::Bifurcation});
        for (const std::size_t c : at_cut[k]) start_node[c] = next;
      } else {
        next = static_cast<int>(cl.nodes.size());
        cl.nodes.push_back({pieces[k].back(), at_end.empty() ? NodeKind::End : NodeKind::Bifurcation});
        for (const std::size_t c : at_end) start_node[c] = next;
      }
      segments.push_back({pieces[k], node, next, k == 0 && p.parent < 0 && p.flat_first,
                          k + 1 == pieces.size() && p.flat_last});
      node = next;
    }
    targets[p.end].rep.position_mm = p.line.back();
  }
  return segments;
}

void measure_branches(const DistanceGrid& grid, const std::vector<Segment>& segments, double step_mm, int threads,
                      Centreline& cl) {
  std::vector<std::vector<CentrelinePoint>> seg_points(segments.size());
  for (std::size_t s = 0; s < segments.size(); ++s) seg_points[s] = measure_segment(grid, segments[s], cl, step_mm, threads);
  for (std::size_t s = 0; s < segments.size(); ++s) {
    CentrelineBranch b;
    b.points = std::move(seg_points[s]);
    b.start_node = segments[s].start;
    b.end_node = segments[s].end;
    cl.branches.push_back(std::move(b));
  }
  recompute_arc_and_tangents(cl);
}

}  // namespace endoproto::centreline_steps
