#include "stages/centreline/extract_centreline.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <numbers>
#include <numeric>
#include <thread>

#include "formats/error.hpp"
#include "stages/centreline/centring.hpp"
#include "stages/centreline/lumen_voxels.hpp"
#include "stages/centreline/minimal_paths.hpp"
#include "stages/centreline/polyline_ops.hpp"
#include "stages/common/available_cpus.hpp"

namespace endoproto {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string format_point(const Eigen::Vector3d& p) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f)", p.x(), p.y(), p.z());
  return buf;
}

std::string format_mm(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.3f", v);
  return buf;
}

// Runs f(i) for i in [0, n) on `threads` threads (the caller's included). f must not throw.
template <class F>
void parallel_for(std::size_t n, int threads, F&& f) {
  if (threads <= 1 || n < 32) {
    for (std::size_t i = 0; i < n; ++i) f(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (;;) {
      const std::size_t i0 = next.fetch_add(8);
      if (i0 >= n) return;
      const std::size_t i1 = std::min(n, i0 + 8);
      for (std::size_t i = i0; i < i1; ++i) f(i);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
}

struct Path {
  std::vector<std::int32_t> voxels;  // source side first; a child starts at its parent's voxel
  int end = -1;                      // index into the ends
  int parent = -1;
  Polyline line;                     // centred, LPS mm
  std::vector<double> scale_mm;      // expected duct radius per point of `line`
  bool dropped = false;
  Eigen::Vector3d join_point = Eigen::Vector3d::Zero();  // bifurcation, on the parent's line
  bool fixed_first = false, fixed_last = false;
  bool flat_first = false, flat_last = false;  // ends at an opening, cap or crop plane
};

Eigen::Vector3d voxel_position(const ImageGeometry& g, const LumenVoxels& lumen, std::int32_t v) {
  const auto ijk = lumen.index(v);
  return g.world_from_index(Eigen::Vector3d(double(ijk[0]), double(ijk[1]), double(ijk[2])));
}

// Marks every lumen voxel within radius(v) of the path voxels v: `mark` is called once per voxel
// and ball (it decides whether to keep an earlier mark). A ball whose centre lies within a
// quarter radius of the last marked one, and which is not larger, is skipped: the union of the
// balls kept differs from that of all by about 1 % of the radius, and a tube then costs a few
// balls per radius of length instead of one per voxel.
template <class Radius, class Mark>
void mark_balls(const DistanceGrid& grid, const LumenVoxels& lumen, const std::vector<std::int32_t>& path,
                Radius&& radius, Mark&& mark) {
  const ImageGeometry& g = grid.geometry;
  Eigen::Vector3d last_c = Eigen::Vector3d::Zero();
  double last_r = -1.0;
  for (std::size_t q = 0; q < path.size(); ++q) {
    const std::int32_t v = path[q];
    const double r = radius(v);
    const auto c = lumen.index(v);
    const Eigen::Vector3d pc = g.world_from_index(Eigen::Vector3d(double(c[0]), double(c[1]), double(c[2])));
    if (last_r > 0.0 && q + 1 < path.size() && (pc - last_c).norm() < 0.25 * last_r && r <= 1.05 * last_r) continue;
    last_c = pc;
    last_r = r;
    std::int64_t lo[3], hi[3], rr[3];
    for (int a = 0; a < 3; ++a) {
      rr[a] = static_cast<std::int64_t>(std::floor(r / g.spacing_mm[a]));
      lo[a] = std::max<std::int64_t>(0, c[a] - rr[a]);
      hi[a] = std::min<std::int64_t>(g.size[a] - 1, c[a] + rr[a]);
    }
    const double r2 = r * r;
    for (std::int64_t k = lo[2]; k <= hi[2]; ++k) {
      const double dz = double(k - c[2]) * g.spacing_mm[2];
      for (std::int64_t j = lo[1]; j <= hi[1]; ++j) {
        const double dy = double(j - c[1]) * g.spacing_mm[1];
        const double dyz = dy * dy + dz * dz;
        if (dyz > r2) continue;
        for (std::int64_t i = lo[0]; i <= hi[0]; ++i) {
          const double dx = double(i - c[0]) * g.spacing_mm[0];
          if (dx * dx + dyz > r2) continue;
          const std::int32_t w = lumen.id(i, j, k);
          if (w >= 0) mark(w, q);
        }
      }
    }
  }
}

// Cuts the end of `line` where it leaves the box of voxel centres, or extends it along its last
// tangent when it stops short (by at most max_extend_mm): to the box, or to the wall ahead if
// that comes first (the cap of a grid padded beyond the scan).
void run_to_box(Polyline& line, bool at_end, const DistanceGrid& grid, double max_extend_mm) {
  const ImageGeometry& g = grid.geometry;
  if (line.size() < 2) return;
  if (!at_end) std::reverse(line.begin(), line.end());
  int last_inside = static_cast<int>(line.size()) - 1;
  while (last_inside >= 0 && !inside_grid_box(g, line[last_inside], 1e-6)) --last_inside;
  if (last_inside >= 0) {
    if (last_inside < static_cast<int>(line.size()) - 1) {
      const Eigen::Vector3d a = line[last_inside], b = line[last_inside + 1];
      const Eigen::Vector3d dir = (b - a).normalized();
      const double s = exit_distance_from_box(g, a, dir);
      line.resize(static_cast<std::size_t>(last_inside) + 1);
      if (s > 1e-9 && s <= (b - a).norm() + 1e-9) line.push_back(a + s * dir);
    } else {
      const int n = static_cast<int>(line.size());
      const int base = std::max(0, n - 4);
      const Eigen::Vector3d d = line[n - 1] - line[base];
      if (d.norm() > 0.0) {
        const Eigen::Vector3d t = d.normalized();
        double s = exit_distance_from_box(g, line.back(), t);
        const WallHit wall = cast_to_wall(grid, line.back(), t, max_extend_mm);
        if (wall.found && wall.distance_mm < s) s = wall.distance_mm;
        if (s > 1e-9 && s <= max_extend_mm) line.push_back(line.back() + s * t);
      }
    }
  }
  if (line.size() < 2) line.push_back(line.back());
  if (!at_end) std::reverse(line.begin(), line.end());
}

// Same for a cap plane through c with outward normal n.
void run_to_plane(Polyline& line, bool at_end, const Eigen::Vector3d& c, const Eigen::Vector3d& n,
                  double max_extend_mm) {
  if (line.size() < 2 || !(n.norm() > 0.0)) return;
  if (!at_end) std::reverse(line.begin(), line.end());
  auto side = [&](const Eigen::Vector3d& p) { return (p - c).dot(n); };
  int last_inside = static_cast<int>(line.size()) - 1;
  while (last_inside >= 0 && side(line[last_inside]) > 0.0) --last_inside;
  if (last_inside >= 0) {
    if (last_inside < static_cast<int>(line.size()) - 1) {
      const Eigen::Vector3d a = line[last_inside], b = line[last_inside + 1];
      const double fa = side(a), fb = side(b);
      line.resize(static_cast<std::size_t>(last_inside) + 1);
      if (fb - fa > 0.0) line.push_back(a + (-fa / (fb - fa)) * (b - a));
    } else {
      const int m = static_cast<int>(line.size());
      const Eigen::Vector3d d = line[m - 1] - line[std::max(0, m - 4)];
      if (d.norm() > 0.0) {
        const Eigen::Vector3d t = d.normalized();
        const double tn = t.dot(n);
        const double s = tn > 0.2 ? -side(line.back()) / tn : -1.0;
        if (s > 1e-9 && s <= max_extend_mm) line.push_back(line.back() + s * t);
      }
    }
  }
  if (line.size() < 2) line.push_back(line.back());
  if (!at_end) std::reverse(line.begin(), line.end());
}

// Cubic Hermite curve from a (unit tangent ta) to b (tb), a excluded, b included, at about
// `step` spacing; tangents scaled by the chord, so a straight configuration gives a straight line.
void append_hermite(Polyline& out, const Eigen::Vector3d& a, const Eigen::Vector3d& ta, const Eigen::Vector3d& b,
                    const Eigen::Vector3d& tb, double step) {
  const double chord = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::lround(chord / step)));
  for (int k = 1; k <= n; ++k) {
    const double u = double(k) / n, u2 = u * u, u3 = u2 * u;
    out.push_back((2 * u3 - 3 * u2 + 1) * a + (u3 - 2 * u2 + u) * chord * ta + (-2 * u3 + 3 * u2) * b +
                  (u3 - u2) * chord * tb);
  }
}

// Direction of a polyline at vertex i looking towards increasing (dir > 0) or decreasing index,
// over up to `span` vertices.
Eigen::Vector3d direction_at(const Polyline& l, int i, int dir, int span) {
  const int j = std::clamp(i + dir * span, 0, static_cast<int>(l.size()) - 1);
  const Eigen::Vector3d d = dir > 0 ? Eigen::Vector3d(l[j] - l[i]) : Eigen::Vector3d(l[i] - l[j]);
  return d.norm() > 0.0 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d::Zero();
}

// A blind end: the minimal path ends at the voxel farthest from the source, on the wall: at the
// apex of a round cap, or in a corner of a lumen cropped flat (the duct goes on beyond the
// segmentation, as in a level set cut between seed planes).
//  - A flat end is recognised from the anchor A, the line's point two depths before the tip,
//    and the line's direction t there: the wall ahead is a plane facing t (its normal within 30
//    degrees of t), and from the point P one radius before it, rays at 45 degrees about t are
//    sqrt(2) times longer than the one along t (as long for a round cap). The line then runs
//    straight on from A to the plane, as at an opening, instead of into the crop's corner; it
//    is kept from A for as long as it stays near that segment.
//  - Along the medial axis of a round cap of radius R the depth is R - (s - s_c), s_c the cap's
//    centre, while along a duct it changes slowly (slope = the taper): the steep stretch (slope
//    > 1/2) at the end of the line is the cap; each of its points gives s_c = s - (R - depth)
//    and the line ends at their median.
// R is measured at the wall (centring.hpp): the grid's depth on the axis is smoothed by the
// interpolation of the ridge, by about a third of a voxel.
enum class BlindEnd { Removed, Round, Flat };

bool run_to_flat_end(Polyline& line, const DistanceGrid& grid, double step, const std::vector<double>& arcs,
                     const std::vector<double>& depth) {
  const int n = static_cast<int>(line.size());
  const double h = grid.geometry.spacing_mm.minCoeff();
  int k = n - 1;
  double dmax = std::max(depth[k], h);
  while (k > 0 && arcs.back() - arcs[k] < 2.0 * dmax + 2.0 * h) {
    --k;
    dmax = std::max(dmax, depth[k]);
  }
  const Eigen::Vector3d a = line[k];
  const int span = std::max(2, static_cast<int>(std::lround(0.5 * dmax / step)));
  const Eigen::Vector3d t = k > 0 ? direction_at(line, k, -1, span) : direction_at(line, k, +1, span);
  if (t.norm() == 0.0 || !(depth[k] > 0.0)) return false;
  const double r = inscribed_radius(grid, a, t, depth[k]);
  const double reach = 4.0 * std::max(r, dmax) + 4.0 * h;
  const WallHit ahead = cast_to_wall(grid, a, t, reach);
  if (!ahead.found || ahead.at_border) return false;
  const Eigen::Vector3d e = a + ahead.distance_mm * t;
  const Eigen::Vector3d normal = grid.sample(e, GridInterpolation::CatmullRom).gradient;
  if (!(normal.norm() > 0.0) || normal.normalized().dot(t) < std::cos(30.0 * std::numbers::pi / 180.0)) return false;
  const Eigen::Vector3d pp = a + std::max(0.0, ahead.distance_mm - r) * t;
  const WallHit ahead_p = cast_to_wall(grid, pp, t, reach);
  if (!ahead_p.found || ahead_p.at_border) return false;
  std::vector<double> side;
  const Eigen::Vector3d u = any_perpendicular(t), v = t.cross(u).normalized();
  for (int q = 0; q < 8; ++q) {
    const double th = 2.0 * std::numbers::pi * q / 8.0;
    const Eigen::Vector3d dir = std::sqrt(0.5) * (t + std::cos(th) * u + std::sin(th) * v);
    const WallHit hit = cast_to_wall(grid, pp, dir, 2.0 * reach);
    if (hit.found && !hit.at_border) side.push_back(hit.distance_mm);
  }
  if (side.size() < 4) return false;
  std::nth_element(side.begin(), side.begin() + side.size() / 2, side.end());
  if (!(side[side.size() / 2] > 1.2 * ahead_p.distance_mm)) return false;
  const Eigen::Vector3d ae = e - a;
  const double l2 = ae.squaredNorm();
  const double tol = std::max(0.05 * r, 0.25 * h);
  int keep = k;
  while (keep + 1 < n && l2 > 0.0) {
    const Eigen::Vector3d q = line[keep + 1];
    const double s = (q - a).dot(ae) / l2;
    if (s < 0.0 || s >= 1.0 || (q - (a + s * ae)).norm() > tol) break;
    ++keep;
  }
  const Eigen::Vector3d from = line[keep];
  line.resize(static_cast<std::size_t>(keep) + 1);
  const int m = std::max(1, static_cast<int>(std::lround((e - from).norm() / step)));
  for (int q = 1; q <= m; ++q) line.push_back(from + (double(q) / m) * (e - from));
  return true;
}

BlindEnd finish_blind_end(Polyline& line, const DistanceGrid& grid, double step) {
  const int n = static_cast<int>(line.size());
  if (n < 2) return BlindEnd::Removed;
  std::vector<double> depth(line.size());
  for (int i = 0; i < n; ++i) depth[i] = -grid.distance(line[i], GridInterpolation::CatmullRom);
  const std::vector<double> arcs = polyline_arcs(line);
  if (run_to_flat_end(line, grid, step, arcs, depth)) return BlindEnd::Flat;
  auto slope = [&](int k) {
    const double ds = arcs[k + 1] - arcs[k];
    return ds > 0.0 ? (depth[k] - depth[k + 1]) / ds : 0.0;
  };
  int i = n - 2;
  while (i >= 0 && slope(i) >= 0.5) --i;
  if (i < 0) return BlindEnd::Removed;
  if (i == n - 2) return BlindEnd::Round;
  Eigen::Vector3d t = direction_at(line, i, +1, 2);
  if (t.norm() == 0.0) t = Eigen::Vector3d::UnitX();
  const double r = inscribed_radius(grid, line[i], t, depth[i]);
  std::vector<double> centre;
  for (int j = i + 1; j < n; ++j)
    if (depth[j] > 0.0) centre.push_back(arcs[j] - (r - depth[j]));
  if (centre.empty()) return BlindEnd::Round;
  std::nth_element(centre.begin(), centre.begin() + centre.size() / 2, centre.end());
  const double s_end = std::min(centre[centre.size() / 2], arcs.back());
  if (!(s_end > 0.0)) return BlindEnd::Removed;
  const Eigen::Vector3d end = point_at_arc(line, arcs, s_end);
  int keep = 0;
  while (keep + 1 < n && arcs[keep + 1] < s_end) ++keep;
  line.resize(static_cast<std::size_t>(keep) + 1);
  if ((end - line.back()).norm() > 1e-9) line.push_back(end);
  if (line.size() < 2) line.push_back(line.back());
  return BlindEnd::Round;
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
  const double h = g.spacing_mm.minCoeff();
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

  // 2. Openings and the source.
  std::vector<DuctEnd> ends = find_openings(grid, lumen, mesh, report.notes);
  const std::size_t openings = ends.size();
  auto locate = [&](const Eigen::Vector3d& p, const std::string& field) {
    if (!p.allFinite()) fail(where, field, "point " + format_point(p) + " is not finite");
    const double d = grid.distance(p, GridInterpolation::Trilinear);
    if (!(d < 0.0))
      fail(where, field,
           "point " + format_point(p) + " mm is outside the lumen (signed distance " + format_mm(d) +
               " mm" + (inside_grid_box(g, p, 0.5) ? "" : ", beyond the grid") + ")");
    const std::int32_t v = nearest_lumen_voxel(grid, lumen, p, -d + 2.0 * g.spacing_mm.maxCoeff());
    if (v < 0)
      fail(where, field, "point " + format_point(p) + " mm has no lumen voxel within " +
                             format_mm(-d + 2.0 * g.spacing_mm.maxCoeff()) + " mm");
    return v;
  };

  // Ends: given targets, or the openings plus blind tips seen from a root.
  struct EndRecord {
    DuctEnd end;
    CentrelineEndReport rep;
  };
  auto add_report = [&](const DuctEnd& e, bool used, const std::string& note) {
    CentrelineEndReport r;
    r.kind = e.kind;
    r.position_mm = e.position_mm;
    r.radius_mm = e.radius_mm;
    r.used = used;
    r.note = note;
    return r;
  };
  const std::vector<float> weight = centring_weight(lumen, h);
  // Voxels of an opening's mouth are not blind tips (an oblique cut's far rim lies up to
  // r / cos(angle) from the opening's centre).
  auto near_opening = [&](std::int32_t v) {
    const Eigen::Vector3d p = voxel_position(g, lumen, v);
    for (std::size_t e = 0; e < openings; ++e)
      if ((p - ends[e].position_mm).norm() <= 2.0 * ends[e].radius_mm + 2.0 * h) return true;
    return false;
  };
  // A blind tip's radius: the largest depth met walking from the tip towards the root over twice
  // that depth (a round cap of radius R is R long).
  auto tip_radius = [&](const std::vector<std::int32_t>& path_to_root) {
    double r = 0.0, walked = 0.0;
    for (std::size_t q = 0; q < path_to_root.size(); ++q) {
      if (q > 0)
        walked += (voxel_position(g, lumen, path_to_root[q]) - voxel_position(g, lumen, path_to_root[q - 1])).norm();
      r = std::max(r, double(lumen.depth_mm[path_to_root[q]]));
      if (walked > 2.0 * r + h) break;
    }
    return r;
  };
  // The weighted minimal paths and the geodesic distances from one voxel: independent, so with
  // two threads or more the geodesic one runs on a second thread (the same fields either way).
  auto both_fields = [&](std::int32_t from, PathField& paths, PathField& geo) {
    if (threads < 2) {
      geo = geodesic_distances(lumen, g.spacing_mm, from);
      paths = minimal_paths(lumen, g.spacing_mm, from, weight);
      return;
    }
    std::exception_ptr failure;
    std::thread other([&] {
      try {
        geo = geodesic_distances(lumen, g.spacing_mm, from);
      } catch (...) {
        failure = std::current_exception();
      }
    });
    try {
      paths = minimal_paths(lumen, g.spacing_mm, from, weight);
    } catch (...) {
      other.join();
      throw;
    }
    other.join();
    if (failure) std::rethrow_exception(failure);
  };
  struct Search {
    PathField paths, geodesic;
    std::vector<EndRecord> targets;
    std::vector<CentrelineEndReport> ignored;
  };
  // Minimal paths from `root` (weighted: the paths; geodesic: the farthest-first order) and,
  // unless targets are given, the ends: the openings connected to the root and the blind tips
  // found TEASAR-style (the farthest voxel that no sphere of 1.5 R + 1 voxel around the paths
  // found so far covers, repeatedly).
  auto search = [&](const DuctEnd& root, int root_opening) {
    Search out;
    both_fields(root.voxel, out.paths, out.geodesic);
    if (!options.targets_mm.empty()) return out;
    for (std::size_t e = 0; e < openings; ++e) {
      if (static_cast<int>(e) == root_opening) continue;
      if (!std::isfinite(out.paths.cost[ends[e].voxel])) {
        out.ignored.push_back(add_report(ends[e], false, "not connected to the source"));
        continue;
      }
      if ((ends[e].position_mm - root.position_mm).norm() <= root.radius_mm + ends[e].radius_mm &&
          root.kind != EndKind::Given) {
        out.ignored.push_back(add_report(ends[e], false, "part of the source's opening"));
        continue;
      }
      out.targets.push_back({ends[e], add_report(ends[e], true, "")});
    }
    std::vector<char> covered(static_cast<std::size_t>(lumen.count()), 0);
    auto cover = [&](const std::vector<std::int32_t>& path) {
      mark_balls(grid, lumen, path,
                 [&](std::int32_t v) { return 1.5 * double(lumen.depth_mm[v]) + h; },
                 [&](std::int32_t w, std::size_t) { covered[w] = 1; });
    };
    cover({root.voxel});
    for (const EndRecord& t : out.targets) cover(backtrack(out.paths, t.end.voxel));
    const std::int32_t component = comps.label[root.voxel];
    // Farthest first, ties by voxel index; the keys sit beside the indices (an indirect
    // comparison loads two costs from all over the lumen for each of its n log n calls).
    std::vector<std::pair<double, std::int32_t>> keyed;
    for (std::int32_t v = 0; v < lumen.count(); ++v)
      if (comps.label[v] == component && std::isfinite(out.geodesic.cost[v])) keyed.emplace_back(-out.geodesic.cost[v], v);
    std::sort(keyed.begin(), keyed.end());
    std::vector<std::int32_t> order(keyed.size());
    for (std::size_t k = 0; k < keyed.size(); ++k) order[k] = keyed[k].second;
    constexpr int kMaxTips = 4096;
    int tips = 0;
    for (const std::int32_t v : order) {
      if (covered[v] || lumen.near_border(v) || near_opening(v)) continue;
      if (++tips > kMaxTips) {
        report.notes.push_back("more than 4096 blind tips: the search stopped there");
        break;
      }
      const std::vector<std::int32_t> path = backtrack(out.paths, v);
      cover(path);
      covered[v] = 1;
      DuctEnd e;
      e.kind = EndKind::Blind;
      e.voxel = v;
      e.position_mm = voxel_position(g, lumen, v);
      e.radius_mm = tip_radius(path);
      out.targets.push_back({e, add_report(e, true, "")});
    }
    return out;
  };

  DuctEnd source;
  Search found;
  if (options.source_mm) {
    source.kind = EndKind::Given;
    source.position_mm = *options.source_mm;
    source.voxel = locate(*options.source_mm, "source");
    source.radius_mm = -grid.distance(source.position_mm, GridInterpolation::Trilinear);
    found = search(source, -1);
  } else {
    // A first search from the widest opening (or, in a closed lumen, from the deepest voxel of
    // the largest component) finds the ends; the source is the widest of them, and the search
    // is run again from it when it is another one.
    DuctEnd root;
    int root_opening = -1;
    for (std::size_t e = 0; e < openings; ++e)
      if (root_opening < 0 || ends[e].radius_mm > ends[root_opening].radius_mm) root_opening = static_cast<int>(e);
    if (root_opening >= 0) {
      root = ends[root_opening];
    } else {
      const std::int32_t big = static_cast<std::int32_t>(
          std::max_element(comps.voxels.begin(), comps.voxels.end()) - comps.voxels.begin());
      for (std::int32_t v = 0; v < lumen.count(); ++v)
        if (comps.label[v] == big && (root.voxel < 0 || lumen.depth_mm[v] > lumen.depth_mm[root.voxel])) root.voxel = v;
      root.kind = EndKind::Given;  // not an end: only where the first search starts
      root.position_mm = voxel_position(g, lumen, root.voxel);
      root.radius_mm = lumen.depth_mm[root.voxel];
    }
    found = search(root, root_opening);
    int widest = -1;
    for (std::size_t t = 0; t < found.targets.size(); ++t)
      if (widest < 0 || found.targets[t].end.radius_mm > found.targets[widest].end.radius_mm) widest = static_cast<int>(t);
    const bool root_is_end = root_opening >= 0;
    if (widest >= 0 && (!root_is_end || found.targets[widest].end.radius_mm > root.radius_mm)) {
      source = found.targets[widest].end;
    }
    if (widest >= 0 && source.voxel >= 0 && !root_is_end) {
      // A closed lumen: the deepest voxel only served to find the ends; seen from there, the
      // spheres along the first path may hide an end near it, so they are searched again from
      // the source.
      found = search(source, -1);
      if (source.kind == EndKind::Blind) report.notes.push_back("the source is a blind tip (the widest end)");
    } else if (widest >= 0 && source.voxel >= 0) {
      // The ends stay those found; only the paths are rerun from the new source.
      Search again;
      both_fields(source.voxel, again.paths, again.geodesic);
      for (std::size_t t = 0; t < found.targets.size(); ++t)
        if (static_cast<int>(t) != widest) again.targets.push_back(found.targets[t]);
      if (root_is_end) again.targets.push_back({root, add_report(root, true, "")});
      again.ignored = std::move(found.ignored);
      found = std::move(again);
      if (source.kind == EndKind::Blind) report.notes.push_back("the source is a blind tip (the widest end)");
    } else {
      source = root;
    }
  }
  const std::int32_t component = comps.label[source.voxel];
  report.component_voxels = comps.voxels[component];
  const PathField& paths_field = found.paths;
  const PathField& geodesic = found.geodesic;
  std::vector<EndRecord>& targets = found.targets;
  std::vector<CentrelineEndReport>& ignored = found.ignored;
  lap("paths_and_ends");

  if (!options.targets_mm.empty()) {
    for (std::size_t t = 0; t < options.targets_mm.size(); ++t) {
      const std::string field = "targets[" + std::to_string(t) + "]";
      DuctEnd e;
      e.kind = EndKind::Given;
      e.position_mm = options.targets_mm[t];
      e.voxel = locate(e.position_mm, field);
      if ((e.position_mm - source.position_mm).norm() < 1e-9)
        fail(where, field, "point " + format_point(e.position_mm) + " mm coincides with the source: no branch to trace");
      e.radius_mm = -grid.distance(e.position_mm, GridInterpolation::Trilinear);
      if (!std::isfinite(paths_field.cost[e.voxel]))
        fail(where, field,
             "point " + format_point(e.position_mm) + " mm is not reachable from the source " +
                 format_point(source.position_mm) + " mm: the lumen is disconnected between them");
      targets.push_back({e, add_report(e, true, "")});
    }
  }
  if (targets.empty())
    fail(where, "distance",
         "the lumen connected to the source " + format_point(source.position_mm) +
             " mm has no other end: nothing to trace");
  // Longest first: the first path is the trunk plus its longest branch.
  std::stable_sort(targets.begin(), targets.end(), [&](const EndRecord& a, const EndRecord& b) {
    return geodesic.cost[a.end.voxel] > geodesic.cost[b.end.voxel];
  });

  // 4. Paths joined into a tree.
  std::vector<Path> paths;
  std::vector<std::int32_t> owner_path(static_cast<std::size_t>(lumen.count()), -1);
  std::vector<std::int32_t> owner_index(static_cast<std::size_t>(lumen.count()), -1);
  auto capture = [&](int p, std::size_t from) {
    const std::vector<std::int32_t>& vox = paths[p].voxels;
    std::vector<std::int32_t> part(vox.begin() + static_cast<std::ptrdiff_t>(from), vox.end());
    mark_balls(grid, lumen, part, [&](std::int32_t v) { return 0.5 * double(lumen.depth_mm[v]) + h; },
               [&](std::int32_t w, std::size_t q) {
                 if (owner_path[w] < 0) {
                   owner_path[w] = p;
                   owner_index[w] = static_cast<std::int32_t>(from + q);
                 }
               });
  };
  for (std::size_t t = 0; t < targets.size(); ++t) {
    std::vector<std::int32_t> raw = backtrack(paths_field, targets[t].end.voxel);
    std::reverse(raw.begin(), raw.end());
    Path p;
    p.end = static_cast<int>(t);
    if (paths.empty()) {
      p.voxels = raw;
      paths.push_back(p);
      capture(0, 0);
      continue;
    }
    int q = static_cast<int>(raw.size()) - 1;
    while (q >= 0 && owner_path[raw[q]] < 0) --q;
    if (q < 0) q = 0;  // unreachable: the source voxel is always captured by the first path
    const int parent = std::max(0, owner_path[raw[q]]);
    // The ball that captured raw[q] is centred up to a few voxels along the parent from the
    // parent voxel nearest to it, which is where the child joins.
    const std::vector<std::int32_t>& pv = paths[parent].voxels;
    const int centre = std::max(0, owner_index[raw[q]]);
    const Eigen::Vector3d at = voxel_position(g, lumen, raw[q]);
    int nearest = centre;
    double best_d = INFINITY;
    const int window = 4 * static_cast<int>(std::ceil((0.5 * lumen.depth_mm[pv[centre]] + h) / h)) + 2;
    for (int k = std::max(0, centre - window); k < std::min<int>(static_cast<int>(pv.size()), centre + window + 1); ++k) {
      const double d = (voxel_position(g, lumen, pv[k]) - at).squaredNorm();
      if (d < best_d) {
        best_d = d;
        nearest = k;
      }
    }
    const std::int32_t join_voxel = pv[nearest];
    if (q == static_cast<int>(raw.size()) - 1 && targets[t].end.kind != EndKind::Given) {
      targets[t].rep.used = false;
      targets[t].rep.note = "within the capture zone of an earlier branch";
      continue;
    }
    p.parent = parent;
    p.voxels.push_back(join_voxel);
    p.voxels.insert(p.voxels.end(), raw.begin() + q + 1, raw.end());
    if (p.voxels.size() < 2) p.voxels.push_back(raw.back());
    paths.push_back(p);
    capture(static_cast<int>(paths.size()) - 1, 1);
  }
  lap("tree");

  // 5. Geometry: smoothed, resampled, centred paths.
  // Centred points every voxel, at most every 0.5 mm (the default output step). Not tied to the
  // output step: the same duct then gives the same line, and the same radii, at every step, the
  // output points being a resampling of it.
  const double step_c = std::min(0.5, h);
  for (Path& p : paths) {
    const EndRecord& target = targets[p.end];
    Polyline pts;
    std::vector<double> depth;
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
    // The local duct radius along the path: a running maximum of the voxel depths over about two
    // typical radii (at an opening's plane or a cap the depth is only the distance to it).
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
  lap("centring");

  // 6. Ends and junctions.
  const double extend = 2.0 * h;
  std::string source_note;
  auto finish_end = [&](Path& p, const DuctEnd& e, bool at_end) {
    const double scale = at_end ? p.scale_mm.back() : p.scale_mm.front();
    switch (e.kind) {
      case EndKind::Opening:
        run_to_box(p.line, at_end, grid, scale + extend);
        (at_end ? p.flat_last : p.flat_first) = true;
        break;
      case EndKind::Cap:
        run_to_plane(p.line, at_end, e.position_mm, e.normal, scale + extend);
        (at_end ? p.flat_last : p.flat_first) = true;
        break;
      case EndKind::Blind: {
        if (!at_end) std::reverse(p.line.begin(), p.line.end());
        const BlindEnd kind = finish_blind_end(p.line, grid, step_c);
        if (!at_end) std::reverse(p.line.begin(), p.line.end());
        if (kind == BlindEnd::Removed) p.dropped = p.parent >= 0;
        if (kind == BlindEnd::Flat) {
          (at_end ? targets[p.end].rep.note : source_note) = "flat end: runs on to its plane";
          (at_end ? p.flat_last : p.flat_first) = true;
        }
        break;
      }
      case EndKind::Given: break;
    }
  };
  for (Path& p : paths) {
    if (p.parent < 0) finish_end(p, source, false);
    finish_end(p, targets[p.end].end, true);
    if (p.dropped) {
      targets[p.end].rep.used = false;
      targets[p.end].rep.note = "blind tip inside its parent's sphere: pruned";
      ++report.pruned_branches;
    }
  }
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
      const double threshold = std::max(options.min_branch_length_mm, 2.0 * r_join);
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
  // The junctions of the branches kept are rebuilt as forks (bridge_junction).
  for (std::size_t c = 1; c < paths.size(); ++c) {
    Path& p = paths[c];
    if (p.dropped || p.parent < 0 || paths[p.parent].dropped) continue;
    const Eigen::Vector3d j0 = p.join_point;
    const double rho = std::max(-grid.distance(j0, GridInterpolation::CatmullRom), h);
    bridge_junction(paths[p.parent].line, p.line, j0, rho, grid, step_c, p.join_point);
  }
  lap("ends_and_junctions");

  // 7. Nodes, branches, resampling and radii.
  Centreline& cl = result.centreline;
  cl.nodes.push_back({paths[0].line.front(), NodeKind::Source});
  std::vector<int> start_node(paths.size(), -1);
  start_node[0] = 0;
  struct Segment {
    Polyline line;
    int start, end;
    bool flat_start = false, flat_end = false;
  };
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
  std::vector<std::vector<CentrelinePoint>> seg_points(segments.size());
  for (std::size_t s = 0; s < segments.size(); ++s) {
    Polyline line = resample_uniform(segments[s].line, options.step_mm);
    line.front() = cl.nodes[segments[s].start].position_mm;
    line.back() = cl.nodes[segments[s].end].position_mm;
    // Radii are measured every voxel along the segment (the sphere changes over a radius, not a
    // voxel), whatever the output step, and interpolated linearly in between.
    Polyline probe = resample_uniform(segments[s].line, h);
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
      if (segments[s].flat_end && (probe.back() - probe[i]).norm() <= 2.0 * std::max(depth, h) + h) side = +1;
      if (segments[s].flat_start && (probe.front() - probe[i]).norm() <= 2.0 * std::max(depth, h) + h) side = -1;
      radius[i] = inscribed_radius(grid, probe[i], tangent[i], scale, side);
    });
    // On the plane of an opening, cap or crop the normal plane, tilted by the line's last
    // wiggle, would meet that plane: the radius there is the one a voxel in.
    for (const bool at_end : {false, true}) {
      if (!(at_end ? segments[s].flat_end : segments[s].flat_start) || probe.size() < 2) continue;
      const Eigen::Vector3d tip = at_end ? probe.back() : probe.front();
      const int n = static_cast<int>(probe.size());
      int inner = at_end ? n - 1 : 0;
      const int dir = at_end ? -1 : 1;
      while (inner + dir >= 0 && inner + dir < n && (probe[inner] - tip).norm() < h) inner += dir;
      for (int i = at_end ? n - 1 : 0; i != inner; i += dir) radius[i] = radius[inner];
    }
    const std::vector<double> probe_arcs = polyline_arcs(probe), line_arcs = polyline_arcs(line);
    const double scale = probe_arcs.back() > 0.0 ? probe_arcs.back() / std::max(line_arcs.back(), 1e-300) : 0.0;
    std::vector<CentrelinePoint>& pts = seg_points[s];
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
  }
  for (std::size_t s = 0; s < segments.size(); ++s) {
    CentrelineBranch b;
    b.points = std::move(seg_points[s]);
    b.start_node = segments[s].start;
    b.end_node = segments[s].end;
    cl.branches.push_back(std::move(b));
  }
  recompute_arc_and_tangents(cl);
  lap("resample_and_radii");

  // Report.
  CentrelineEndReport src = add_report(source, true, source_note);
  src.is_source = true;
  src.position_mm = cl.nodes[0].position_mm;
  report.ends.push_back(src);
  for (const EndRecord& t : targets) report.ends.push_back(t.rep);
  for (const CentrelineEndReport& r : ignored) report.ends.push_back(r);
  report.branches = branch_statistics(cl);
  report.total_s = seconds_since(t_start);
  return result;
}

}  // namespace endoproto
