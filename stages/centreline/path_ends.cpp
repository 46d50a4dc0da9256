// Step 5 of the centreline: each line run to its ends (centreline_steps.hpp).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "stages/centreline/centreline_steps.hpp"
#include "stages/centreline/centring.hpp"

namespace endoproto::centreline_steps {

namespace {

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

// A given end (source or target) off the duct's axis: the centred line runs from the point to
// the medial line within a voxel or two, a hook (on the aorta sample a 90 degree turn within a
// millimetre, 1 mm off the axis). The line now leaves the point along the duct's axis (the
// centred line's direction `length_mm` on) and joins the centred line there by a cubic Hermite
// curve: an offset d is taken up with a curvature of at most 6 d / length^2.
void ease_given_end(Polyline& line, bool at_end, double length_mm, double step) {
  if (line.size() < 3) return;
  if (at_end) std::reverse(line.begin(), line.end());
  const std::vector<double> arcs = polyline_arcs(line);
  const int n = static_cast<int>(line.size());
  int k = 1;
  while (k < n - 1 && arcs[k] < length_mm) ++k;
  const int span = std::max(2, static_cast<int>(std::lround(0.5 * length_mm / step)));
  const Eigen::Vector3d axis = direction_at(line, k, +1, span);
  if (k < n - 1 && axis.norm() > 0.0 && 2.0 * arcs[k] <= arcs.back()) {
    Polyline out{line.front()};
    append_hermite(out, line.front(), axis, line[k], axis, step);
    out.insert(out.end(), line.begin() + k + 1, line.end());
    line = out;
  }
  if (at_end) std::reverse(line.begin(), line.end());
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

// One end of p's line, of kind e.kind: the line's first point (at_end false) or its last.
void finish_end(const DistanceGrid& grid, Path& p, const DuctEnd& e, bool at_end, std::string& note) {
  const double h = grid.geometry.spacing_mm.minCoeff();
  const double step_c = centring_step(grid.geometry);
  const double extend = 2.0 * h;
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
        note = "flat end: runs on to its plane";
        (at_end ? p.flat_last : p.flat_first) = true;
      }
      break;
    }
    case EndKind::Given:
      ease_given_end(p.line, at_end, 2.0 * scale, step_c);
      break;
  }
}

}  // namespace

void finish_path_ends(const DistanceGrid& grid, const DuctEnd& source, std::vector<EndRecord>& targets,
                      std::vector<Path>& paths, std::string& source_note, CentrelineReport& report) {
  for (Path& p : paths) {
    if (p.parent < 0) finish_end(grid, p, source, false, source_note);
    finish_end(grid, p, targets[p.end].end, true, targets[p.end].rep.note);
    if (p.dropped) {
      targets[p.end].rep.used = false;
      targets[p.end].rep.note = "blind tip inside its parent's sphere: pruned";
      ++report.pruned_branches;
    }
  }
}

}  // namespace endoproto::centreline_steps
