// Step 6 of the centreline: junctions and forks (centreline_steps.hpp).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "stages/centreline/centreline_steps.hpp"
#include "stages/centreline/centring.hpp"

namespace endoproto::centreline_steps {

namespace {


// The junction of `child` (starting near j0) with `parent`. Inside it the sections of the two
// merge and centre nowhere, so both lines are rebuilt there as a fork:
//  - its extent: at least one junction radius rho about j0, out to the first of two successive
//    unclean sections (centring.hpp) met coming in from three junction radii away, so that a
//    stray clean section inside the junction does not end it early;
//  - the fork point F on the trunk: where the trunk's section begins to elongate (the branches'
//    lumens separating: 0.05 beyond the trunk's own elongation farther upstream), and no later
//    than the junction's upstream end;
//  - from F, a cubic Hermite curve to each branch's first clean point, leaving F halfway between
//    the trunk's direction and the chord and arriving along the branch's direction.
// For tubes meeting at an angle this rounds the corner inside the junction (the medial axis does
// too); branches leaving tangentially, as at an aortic bifurcation, are followed closely. `joint`
// receives F, a vertex of both lines.
void bridge_junction(Polyline& parent, Polyline& child, const Eigen::Vector3d& j0, double rho,
                     const DistanceGrid& grid, double step, Eigen::Vector3d& joint) {
  joint = j0;
  const int np = static_cast<int>(parent.size()), nc = static_cast<int>(child.size());
  int near = 0;
  for (int i = 1; i < np; ++i)
    if ((parent[i] - j0).squaredNorm() < (parent[near] - j0).squaredNorm()) near = i;
  const double h = grid.geometry.spacing_mm.minCoeff();
  auto unclean = [&](const Polyline& l, int i, int dir) {
    const Eigen::Vector3d t = direction_at(l, i, dir, 2);
    if (t.norm() == 0.0) return true;
    const CrossSection cs = centre_cross_section(grid, l[i], t, rho, 1);
    return !cs.clean(std::max(0.25 * h, 0.05 * cs.radius_mm));
  };
  // From vertex `from` (near j0) in direction `dir`: the first clean vertex outside the junction,
  // or an index off the line when the line ends inside it.
  auto extent = [&](const Polyline& l, int from, int dir) {
    const int n = static_cast<int>(l.size());
    int far = from;
    while (far + dir >= 0 && far + dir < n && (l[far] - j0).norm() <= 3.0 * rho) far += dir;
    if ((l[far] - j0).norm() < rho) return far + dir;
    for (int i = far; i != from - dir; i -= dir) {
      const int next = i - dir;  // one vertex closer to j0
      if ((l[i] - j0).norm() < rho || (unclean(l, i, dir) && next >= 0 && next < n && unclean(l, next, dir)))
        return i + dir;
    }
    return from;
  };
  const int lo = extent(parent, near, -1);
  const int hi = extent(parent, near, +1);
  const int m = extent(child, 0, +1);
  if (lo < 0 || m >= nc) return;  // the junction is at the source, or the child is a stub
  const int span = std::max(2, static_cast<int>(std::lround(rho / step)));
  auto aspect = [&](int i) {
    const Eigen::Vector3d t = direction_at(parent, i, -1, span);
    return t.norm() > 0.0 ? section_aspect(grid, parent[i], t, rho) : 0.0;
  };
  int up = lo;
  while (up > 0 && (parent[up] - j0).norm() < 3.0 * rho) --up;
  int base_end = up;
  while (base_end > 0 && (parent[base_end] - j0).norm() < 6.0 * rho) --base_end;
  std::vector<double> base;
  for (int i = up; i >= base_end; i -= std::max(1, span / 2)) {
    const double a = aspect(i);
    if (a > 0.0) base.push_back(a);
  }
  double baseline = 1.0;
  if (!base.empty()) {
    std::nth_element(base.begin(), base.begin() + base.size() / 2, base.end());
    baseline = base[base.size() / 2];
  }
  int fork = lo;
  for (int i = up; i + 1 <= lo; ++i) {
    if (aspect(i) > baseline + 0.05 && aspect(i + 1) > baseline + 0.05) {
      fork = std::max(0, i - 1);
      break;
    }
  }
  joint = parent[fork];
  Eigen::Vector3d trunk = direction_at(parent, fork, -1, span);
  if (trunk.norm() == 0.0) trunk = direction_at(parent, fork, +1, span);
  auto lead = [&](Polyline& out, const Polyline& l, int at) {
    const Eigen::Vector3d to = l[at];
    Eigen::Vector3d t_to = direction_at(l, at, +1, span);
    const Eigen::Vector3d chord = (to - joint).norm() > 0.0 ? Eigen::Vector3d((to - joint).normalized()) : trunk;
    if (t_to.norm() == 0.0) t_to = chord;
    Eigen::Vector3d t0 = trunk + chord;
    t0 = t0.norm() > 0.0 ? Eigen::Vector3d(t0.normalized()) : chord;
    append_hermite(out, joint, t0, to, t_to, step);
  };
  Polyline p2(parent.begin(), parent.begin() + fork + 1);
  if (hi < np) {
    lead(p2, parent, hi);
    p2.insert(p2.end(), parent.begin() + hi + 1, parent.end());
  }
  parent = p2;
  Polyline c2{joint};
  lead(c2, child, m);
  c2.insert(c2.end(), child.begin() + m + 1, child.end());
  child = c2;
}

// Moves a point that lies on or outside the wall back into the lumen, up the distance's
// gradient to a depth of half a voxel (Newton steps on the C1 interpolant, at most eight). A thin
// branch's smoothed path, or a fork's bridge, can cut across the wall of a tube one or two
// voxels wide; there the inscribed sphere would have no radius. Points inside are left as they
// are, and the result depends on the position alone, so a fork point shared by two lines moves
// alike on both.
Eigen::Vector3d pull_into_lumen(const DistanceGrid& grid, const Eigen::Vector3d& p, double h) {
  DistanceSample d = grid.sample(p, GridInterpolation::CatmullRom);
  if (d.distance_mm < 0.0) return p;
  Eigen::Vector3d q = p;
  for (int it = 0; it < 8 && !(d.distance_mm <= -0.5 * h); ++it) {
    const double g2 = d.gradient.squaredNorm();
    if (!(g2 > 1e-6)) break;
    const Eigen::Vector3d next = q - (d.distance_mm + 0.5 * h) / g2 * d.gradient;
    if (!next.allFinite() || (next - q).norm() > 2.0 * h + std::abs(d.distance_mm)) break;
    q = next;
    d = grid.sample(q, GridInterpolation::CatmullRom);
  }
  return d.distance_mm < 0.0 ? q : p;
}

void detach_from_parents(const DistanceGrid& grid, std::vector<EndRecord>& targets, std::vector<Path>& paths,
                         CentrelineReport& report) {
  const double h = grid.geometry.spacing_mm.minCoeff();
  // A child's first points may run on its parent's centred line: the junction is where it leaves.
  for (std::size_t c = 1; c < paths.size(); ++c) {
    Path& p = paths[c];
    if (p.dropped || p.parent < 0) continue;
    const Polyline& parent = paths[p.parent].line;
    const double r_parent = -grid.distance(p.line.front(), GridInterpolation::CatmullRom);
    const double tau = std::max(0.5 * h, 0.1 * std::max(r_parent, 0.0));
    std::size_t m = 1;
    while (m < p.line.size() && project_on_polyline(parent, p.line[m]).distance_mm <= tau) ++m;
    if (m >= p.line.size()) {
      if (targets[p.end].end.kind != EndKind::Given) {
        p.dropped = true;
        targets[p.end].rep.used = false;
        targets[p.end].rep.note = "runs along an earlier branch: pruned";
        ++report.pruned_branches;
        continue;
      }
      m = p.line.size() - 1;
    }
    const Eigen::Vector3d j0 = project_on_polyline(parent, p.line[m - 1]).point;
    Polyline line{j0};
    line.insert(line.end(), p.line.begin() + static_cast<std::ptrdiff_t>(m), p.line.end());
    if (line.size() < 2) line.push_back(p.line.back());
    p.line = line;
    p.join_point = j0;
  }
}

void prune_short_leaves(const DistanceGrid& grid, double min_branch_length_mm, std::vector<EndRecord>& targets,
                        std::vector<Path>& paths, CentrelineReport& report) {
  // Spurious leaves are pruned until none is left (a branch with a child is no leaf): those whose
  // end lies closer to the parent's line than max(min_branch_length_mm, 2 junction radii), as a
  // bump on the wall or a dent at a junction does.
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<int> kids(paths.size(), 0);
    for (const Path& p : paths)
      if (!p.dropped && p.parent >= 0) ++kids[p.parent];
    for (std::size_t c = 1; c < paths.size(); ++c) {
      Path& p = paths[c];
      if (p.dropped || p.parent < 0 || kids[c] > 0 || targets[p.end].end.kind == EndKind::Given) continue;
      const double r_join = std::max(0.0, -grid.distance(p.join_point, GridInterpolation::CatmullRom));
      const double threshold = std::max(min_branch_length_mm, 2.0 * r_join);
      const double reach = project_on_polyline(paths[p.parent].line, p.line.back()).distance_mm;
      if (reach < threshold) {
        p.dropped = true;
        changed = true;
        targets[p.end].rep.used = false;
        targets[p.end].rep.note = "ends within max(min branch length, 2 junction radii) of its parent: pruned";
        ++report.pruned_branches;
      }
    }
  }
}

}  // namespace

void build_junctions(const DistanceGrid& grid, double min_branch_length_mm, std::vector<EndRecord>& targets,
                     std::vector<Path>& paths, CentrelineReport& report) {
  const double h = grid.geometry.spacing_mm.minCoeff();
  const double step_c = centring_step(grid.geometry);
  detach_from_parents(grid, targets, paths, report);
  prune_short_leaves(grid, min_branch_length_mm, targets, paths, report);
  // The junctions of the branches kept are rebuilt as forks (bridge_junction).
  for (std::size_t c = 1; c < paths.size(); ++c) {
    Path& p = paths[c];
    if (p.dropped || p.parent < 0 || paths[p.parent].dropped) continue;
    const Eigen::Vector3d j0 = p.join_point;
    const double rho = std::max(-grid.distance(j0, GridInterpolation::CatmullRom), h);
    bridge_junction(paths[p.parent].line, p.line, j0, rho, grid, step_c, p.join_point);
  }
  // Inner points, and forks, outside the lumen are moved into it; the ends stay on their opening,
  // cap or crop plane (the wall there).
  for (Path& p : paths) {
    if (p.dropped) continue;
    for (std::size_t i = p.parent < 0 ? 1 : 0; i + 1 < p.line.size(); ++i) p.line[i] = pull_into_lumen(grid, p.line[i], h);
    p.join_point = pull_into_lumen(grid, p.join_point, h);
  }
}

}  // namespace endoproto::centreline_steps
