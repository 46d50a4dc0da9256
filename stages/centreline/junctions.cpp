// Step 6 of the centreline: junctions and forks (centreline_steps.hpp).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "stages/centreline/centreline_steps.hpp"
#include "stages/centreline/centring.hpp"

namespace endoproto::centreline_steps {

namespace {

// The deepest point of the lumen in the plane through `seed` normal to t (unit), climbed to from
// seed: the centre of the maximal inscribed sphere of that section nearest the seed (a ridge
// point of the distance). Step-halving ascent along the in-plane gradient of the C1 interpolant,
// steps from a quarter voxel down to 1/50 voxel.
Eigen::Vector3d climb_in_plane(const DistanceGrid& grid, const Eigen::Vector3d& seed, const Eigen::Vector3d& t,
                               double h) {
  Eigen::Vector3d x = seed;
  DistanceSample dx = grid.sample(x, GridInterpolation::CatmullRom);
  double delta = 0.25 * h;
  for (int it = 0; it < 200 && delta > 0.02 * h; ++it) {
    Eigen::Vector3d up = -dx.gradient;
    up -= up.dot(t) * t;
    if (!(up.norm() > 1e-9) || !up.allFinite()) break;
    const Eigen::Vector3d y = x + delta * up.normalized();
    const DistanceSample dy = grid.sample(y, GridInterpolation::CatmullRom);
    if (dy.distance_mm < dx.distance_mm) {
      x = y;
      dx = dy;
      delta = std::min(1.5 * delta, 0.5 * h);
    } else {
      delta *= 0.5;
    }
  }
  return x;
}

// A branch's own medial line inside a junction: from its first clean vertex l[from] back towards
// the fork (towards index 0), the ridge point (climb_in_plane) of each section normal to the
// line, one step apart, until the ridge merges into another: the climb lands within a quarter
// branch radius of the trunk's clean line `stem` (the branch goes on as the trunk does), or it
// jumps that far sideways up a cone's flank (the branch's inscribed spheres stop being maximal:
// they lie inside a larger branch's, whose ridge it jumped to). `points` holds the ridge from the
// merge side to l[from] (from moved on past vertices off their ridge); ok is false when it does
// not merge within `reach` of l[from] or leaves the lumen.
struct BranchRidge {
  bool ok = false, jumped = false;
  int from = 0;  // the vertex of the line it ends at (its own line goes on from there)
  Eigen::Vector3d landing = Eigen::Vector3d::Zero();  // where the last climb ended, on the other ridge
  Polyline points;
};

BranchRidge trace_branch_ridge(const DistanceGrid& grid, const Polyline& stem, const Polyline& l, int from, int span,
                               double step, double reach) {
  BranchRidge out;
  const double h = grid.geometry.spacing_mm.minCoeff();
  const int n_l = static_cast<int>(l.size());
  // A first clean section next to the other branch may still be off its ridge (the neighbour's
  // wall in reach of its rays): the trace starts at the first vertex on it.
  const auto off_ridge = [&](int i) {
    const Eigen::Vector3d t = direction_at(l, i, +1, span);
    const double r = std::max(h, -grid.distance(l[i], GridInterpolation::CatmullRom));
    return t.norm() > 0.0 && (climb_in_plane(grid, l[i], t, h) - l[i]).norm() > std::max(0.5 * h, 0.1 * r);
  };
  for (int i = from; i + span < n_l && (l[i] - l[from]).norm() <= reach && off_ridge(i); ++i) from = i + 1;
  out.from = from;
  Eigen::Vector3d t = direction_at(l, from, +1, span);  // away from the fork
  if (t.norm() == 0.0) return out;
  const double r_b = std::max(h, -grid.distance(l[from], GridInterpolation::CatmullRom));
  const double tol = std::max(h, 0.25 * r_b);
  // The first climb only finds the ridge; the line itself goes on from l[from].
  Eigen::Vector3d on_ridge = climb_in_plane(grid, l[from], t, h);
  Polyline back{l[from]};
  for (int k = 0; k * step <= reach; ++k) {
    const Eigen::Vector3d seed = on_ridge - step * t;
    const Eigen::Vector3d x = climb_in_plane(grid, seed, t, h);
    if (!(grid.distance(x, GridInterpolation::CatmullRom) < 0.0)) return out;
    // Swallowed: the climb ran up a cone's flank (the distance rising nearly as fast as the
    // climb moves), not along a ridge bending towards the fork.
    const double rise = -grid.distance(x, GridInterpolation::CatmullRom) + grid.distance(seed, GridInterpolation::CatmullRom);
    out.jumped = (x - seed).norm() > tol && rise >= 0.7 * (x - seed).norm();
    if (out.jumped || project_on_polyline(stem, x).distance_mm <= tol) {
      out.ok = true;
      out.landing = x;
      // On a scan's distance map the ridge is quantised to the voxels (the EDT far from the wall
      // is off by up to half a voxel): smoothed over +-span vertices (about a radius).
      out.points = smooth_moving_average(Polyline(back.rbegin(), back.rend()), span);
      return out;
    }
    back.push_back(x);
    on_ridge = x;
    const int n = static_cast<int>(back.size());
    if (n > span) {
      const Eigen::Vector3d d = back[n - 1 - span] - back[n - 1];
      if (d.norm() > 0.0) t = d.normalized();
    }
  }
  return out;
}

// Index of the vertex of l nearest q.
int nearest_vertex(const Polyline& l, const Eigen::Vector3d& q) {
  int best = 0;
  for (int i = 1; i < static_cast<int>(l.size()); ++i)
    if ((l[i] - q).squaredNorm() < (l[best] - q).squaredNorm()) best = i;
  return best;
}

// Vertex i of l moved back (towards index 0) by at least `arc` mm along l.
int back_by(const Polyline& l, int i, double arc) {
  for (double a = 0.0; i > 0 && a < arc; --i) a += (l[i] - l[i - 1]).norm();
  return i;
}

// The junction of `child` (starting near j0) with `parent`. Inside it the sections of the two
// merge and centre nowhere, so both lines are rebuilt there as a fork:
//  - its extent: at least one junction radius rho about j0, out to the first of two successive
//    unclean sections (centring.hpp) met coming in from three junction radii away, so that a
//    stray clean section inside the junction does not end it early;
//  - the fork point F on the trunk: where the trunk's section begins to elongate (the branches'
//    lumens separating: 0.05 beyond the trunk's own elongation farther upstream), and no later
//    than the junction's upstream end;
//  - from F, a cubic Hermite curve to each branch's first clean point, leaving F halfway between
//    the trunk's direction and the chord and arriving along the branch's direction;
//  - unless the branches' own ridges (trace_branch_ridge) say the fork is elsewhere: where a
//    thinner branch swallowed by a thicker one leaves it (the two side by side), or a junction
//    radius or more before F where both leave the trunk. Each branch then follows its ridge from
//    a short bridge on, and the fork lies on the medial axis of the union, as the maximal
//    inscribed spheres' centreline's does (VMTK's).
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
  auto trunk_at = [](const Polyline& l, int i, int span_) {
    const Eigen::Vector3d t = direction_at(l, i, -1, span_);
    return t.norm() > 0.0 ? t : direction_at(l, i, +1, span_);
  };
  // From l[from] a cubic Hermite curve to `to`, leaving halfway between l's direction there and
  // the chord and arriving along t_to.
  auto lead = [&](Polyline& out, const Polyline& l, int from, const Eigen::Vector3d& to, Eigen::Vector3d t_to) {
    const Eigen::Vector3d a = l[from], trunk = trunk_at(l, from, span);
    const Eigen::Vector3d chord = (to - a).norm() > 0.0 ? Eigen::Vector3d((to - a).normalized()) : trunk;
    if (t_to.norm() == 0.0) t_to = chord;
    Eigen::Vector3d t0 = trunk + chord;
    t0 = t0.norm() > 0.0 ? Eigen::Vector3d(t0.normalized()) : chord;
    append_hermite(out, a, t0, to, t_to, step);
  };
  // The branches' own ridges (trace_branch_ridge), when one of them is swallowed by the other:
  // a thin branch leaving a thicker one side by side runs inside it for several radii, and the
  // trunk's section elongates only where the two part. The thicker one's ridge goes on from the
  // trunk's (S); the thinner one's (J) leaves it where its spheres become maximal, and the fork is
  // there, moved up S by J's offset from S (the bridge then leaves at no more than about 45
  // degrees). Otherwise (both go on from the trunk, or neither) the fork is placed as above.
  auto by_ridges = [&]() -> bool {
    if (hi >= np) return false;
    const Polyline stem(parent.begin(), parent.begin() + lo + 1);
    const BranchRidge rp = trace_branch_ridge(grid, stem, parent, hi, span, step, 12.0 * rho);
    const BranchRidge rc = trace_branch_ridge(grid, stem, child, m, span, step, 12.0 * rho);
    if (!rp.ok || !rc.ok) return false;
    // The first vertex of a ridge past the ones its smoothing could not settle (the window
    // shrinks towards the ridge's fork side, where the voxels' quantisation remains): bridges
    // run to it.
    auto settled = [&](const Polyline& r) { return std::min(std::max(1, span / 2), static_cast<int>(r.size()) - 1); };
    // An end of a branch's ridge on a line: the vertex nearest where it landed, moved back by the
    // ridge's offset from the line.
    auto fork_on = [&](const Polyline& l, const BranchRidge& r) {
      return back_by(l, nearest_vertex(l, r.landing), project_on_polyline(l, r.points.front()).distance_mm);
    };
    if (!rp.jumped && !rc.jumped) {
      // Both go on from the trunk: the fork where the first of them leaves it, when that is
      // a junction radius or more before F (nearer, F's bridges follow the ridges as closely).
      const int f = std::min(fork_on(stem, rp), fork_on(stem, rc));
      if (f <= 0 || back_by(stem, fork, rho) < f) return false;
      joint = stem[f];
      // Within a junction radius of the fork the sections of both branches still lie in the
      // trunk's sphere, where the distance has a plateau and no sharp ridge: the bridge spans it.
      auto beyond = [&](const Polyline& r) {
        int i = settled(r);
        while (i + 1 < static_cast<int>(r.size()) && (r[i] - joint).norm() < rho) ++i;
        return i;
      };
      const int bp = beyond(rp.points), bc = beyond(rc.points);
      Polyline p2(stem.begin(), stem.begin() + f + 1), c2{joint};
      lead(p2, stem, f, rp.points[bp], direction_at(rp.points, bp, +1, span));
      p2.insert(p2.end(), rp.points.begin() + bp + 1, rp.points.end());
      p2.insert(p2.end(), parent.begin() + rp.from + 1, parent.end());
      lead(c2, stem, f, rc.points[bc], direction_at(rc.points, bc, +1, span));
      c2.insert(c2.end(), rc.points.begin() + bc + 1, rc.points.end());
      c2.insert(c2.end(), child.begin() + rc.from + 1, child.end());
      parent = p2;
      child = c2;
      return true;
    }
    if (rp.jumped && rc.jumped) return false;
    const bool s_is_parent = rc.jumped;
    const BranchRidge& rj = s_is_parent ? rc : rp;
    const Polyline& ls = s_is_parent ? parent : child;
    const Polyline& lj = s_is_parent ? child : parent;
    const int s_from = s_is_parent ? hi : m;
    // S's ridge traced again down to the trunk's line a junction radius before J leaves it, so
    // that the fork lies on S's own ridge.
    const Polyline stem_s(stem.begin(), stem.begin() + back_by(stem, nearest_vertex(stem, rj.landing), rho) + 1);
    const BranchRidge rs = trace_branch_ridge(grid, stem_s, ls, s_from, span, step, 12.0 * rho);
    if (!rs.ok || rs.jumped) return false;
    // S leaves the trunk's line by a bridge as long as twice its offset from it.
    const int ks = settled(rs.points), kj = settled(rj.points);
    const int k0 = back_by(stem_s, nearest_vertex(stem_s, rs.landing),
                           2.0 * project_on_polyline(stem_s, rs.points.front()).distance_mm);
    Polyline sline(stem_s.begin(), stem_s.begin() + k0 + 1);
    lead(sline, stem_s, k0, rs.points[ks], direction_at(rs.points, ks, +1, span));
    sline.insert(sline.end(), rs.points.begin() + ks + 1, rs.points.end());
    sline.insert(sline.end(), ls.begin() + rs.from + 1, ls.end());
    const int f = fork_on(sline, rj);
    if (f <= 0) return false;
    Polyline jline{sline[f]};
    lead(jline, sline, f, rj.points[kj], direction_at(rj.points, kj, +1, span));
    jline.insert(jline.end(), rj.points.begin() + kj + 1, rj.points.end());
    jline.insert(jline.end(), lj.begin() + rj.from + 1, lj.end());
    joint = sline[f];
    if (s_is_parent) {
      parent = sline;
      child = jline;
    } else {
      parent.assign(sline.begin(), sline.begin() + f + 1);
      parent.insert(parent.end(), jline.begin() + 1, jline.end());
      child.assign(sline.begin() + f, sline.end());
    }
    return true;
  };
  if (by_ridges()) return;
  joint = parent[fork];
  Polyline p2(parent.begin(), parent.begin() + fork + 1);
  if (hi < np) {
    lead(p2, parent, fork, parent[hi], direction_at(parent, hi, +1, span));
    p2.insert(p2.end(), parent.begin() + hi + 1, parent.end());
  }
  parent = p2;
  Polyline c2{joint};
  lead(c2, parent, fork, child[m], direction_at(child, m, +1, span));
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
