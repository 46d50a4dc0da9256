// Step 2 of the centreline: the source and the ends (centreline_steps.hpp).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <thread>

#include "formats/error.hpp"
#include "stages/centreline/centreline_steps.hpp"
#include "stages/centreline/centring.hpp"

namespace endoproto::centreline_steps {

namespace {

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

struct Search {
  PathField paths, geodesic;
  std::vector<EndRecord> targets;
  std::vector<CentrelineEndReport> ignored;
};

// What the search for ends works on: the lumen, its openings and the path weights.
class EndFinder {
 public:
  EndFinder(const DistanceGrid& grid, const LumenVoxels& lumen, const LumenComponents& comps,
            const CentrelineOptions& options, const SurfaceMesh* mesh, int threads, CentrelineReport& report)
      : grid_(grid), g_(grid.geometry), lumen_(lumen), comps_(comps), options_(options), where_(options.where),
        threads_(threads), report_(report), h_(grid.geometry.spacing_mm.minCoeff()) {
    ends_ = find_openings(grid, lumen, mesh, report.notes);
    openings_ = ends_.size();
    weight_ = centring_weight(lumen, h_);
  }

  const std::vector<DuctEnd>& openings() const { return ends_; }

  // The lumen voxel of a given point; throws FormatError(where, field) for a point outside the
  // lumen or with no lumen voxel near it.
  std::int32_t locate(const Eigen::Vector3d& p, const std::string& field) const {
    if (!p.allFinite()) fail(where_, field, "point " + format_point(p) + " is not finite");
    const double d = grid_.distance(p, GridInterpolation::Trilinear);
    if (!(d < 0.0))
      fail(where_, field,
           "point " + format_point(p) + " mm is outside the lumen (signed distance " + format_mm(d) +
               " mm" + (inside_grid_box(g_, p, 0.5) ? "" : ", beyond the grid") + ")");
    const std::int32_t v = nearest_lumen_voxel(grid_, lumen_, p, -d + 2.0 * g_.spacing_mm.maxCoeff());
    if (v < 0)
      fail(where_, field, "point " + format_point(p) + " mm has no lumen voxel within " +
                              format_mm(-d + 2.0 * g_.spacing_mm.maxCoeff()) + " mm");
    return v;
  }

  // The weighted minimal paths and the geodesic distances from one voxel: independent, so with
  // two threads or more the geodesic one runs on a second thread (the same fields either way).
  void both_fields(std::int32_t from, PathField& paths, PathField& geo) const {
    if (threads_ < 2) {
      geo = geodesic_distances(lumen_, g_.spacing_mm, from);
      paths = minimal_paths(lumen_, g_.spacing_mm, from, weight_);
      return;
    }
    std::exception_ptr failure;
    std::thread other([&] {
      try {
        geo = geodesic_distances(lumen_, g_.spacing_mm, from);
      } catch (...) {
        failure = std::current_exception();
      }
    });
    try {
      paths = minimal_paths(lumen_, g_.spacing_mm, from, weight_);
    } catch (...) {
      other.join();
      throw;
    }
    other.join();
    if (failure) std::rethrow_exception(failure);
  }

  Search search(const DuctEnd& root, int root_opening) const;

 private:
  // Voxels of an opening's mouth are not blind tips (an oblique cut's far rim lies up to
  // r / cos(angle) from the opening's centre).
  bool near_opening(std::int32_t v) const {
    const Eigen::Vector3d p = voxel_position(g_, lumen_, v);
    for (std::size_t e = 0; e < openings_; ++e)
      if ((p - ends_[e].position_mm).norm() <= 2.0 * ends_[e].radius_mm + 2.0 * h_) return true;
    return false;
  }
  // A blind tip's radius: the largest depth met walking from the tip towards the root over twice
  // that depth (a round cap of radius R is R long).
  double tip_radius(const std::vector<std::int32_t>& path_to_root) const {
    double r = 0.0, walked = 0.0;
    for (std::size_t q = 0; q < path_to_root.size(); ++q) {
      if (q > 0)
        walked += (voxel_position(g_, lumen_, path_to_root[q]) - voxel_position(g_, lumen_, path_to_root[q - 1])).norm();
      r = std::max(r, double(lumen_.depth_mm[path_to_root[q]]));
      if (walked > 2.0 * r + h_) break;
    }
    return r;
  }
  // Farthest first by geodesic distance, ties by voxel index, over the root's component; the keys
  // sit beside the indices (an indirect comparison loads two costs from all over the lumen for
  // each of its n log n calls).
  std::vector<std::int32_t> farthest_first(const PathField& geodesic, std::int32_t component) const {
    std::vector<std::pair<double, std::int32_t>> keyed;
    for (std::int32_t v = 0; v < lumen_.count(); ++v)
      if (comps_.label[v] == component && std::isfinite(geodesic.cost[v])) keyed.emplace_back(-geodesic.cost[v], v);
    std::sort(keyed.begin(), keyed.end());
    std::vector<std::int32_t> order(keyed.size());
    for (std::size_t k = 0; k < keyed.size(); ++k) order[k] = keyed[k].second;
    return order;
  }

  const DistanceGrid& grid_;
  const ImageGeometry& g_;
  const LumenVoxels& lumen_;
  const LumenComponents& comps_;
  const CentrelineOptions& options_;
  const std::string& where_;
  int threads_;
  CentrelineReport& report_;
  double h_;
  std::vector<DuctEnd> ends_;
  std::size_t openings_ = 0;
  std::vector<float> weight_;
};

// Minimal paths from `root` (weighted: the paths; geodesic: the farthest-first order) and,
// unless targets are given, the ends: the openings connected to the root and the blind tips
// found TEASAR-style (the farthest voxel that no sphere of 1.5 R + 1 voxel around the paths
// found so far covers, repeatedly).
Search EndFinder::search(const DuctEnd& root, int root_opening) const {
  Search out;
  both_fields(root.voxel, out.paths, out.geodesic);
  if (!options_.targets_mm.empty()) return out;
  for (std::size_t e = 0; e < openings_; ++e) {
    if (static_cast<int>(e) == root_opening) continue;
    if (!std::isfinite(out.paths.cost[ends_[e].voxel])) {
      out.ignored.push_back(end_report(ends_[e], false, "not connected to the source"));
      continue;
    }
    if ((ends_[e].position_mm - root.position_mm).norm() <= root.radius_mm + ends_[e].radius_mm &&
        root.kind != EndKind::Given) {
      out.ignored.push_back(end_report(ends_[e], false, "part of the source's opening"));
      continue;
    }
    out.targets.push_back({ends_[e], end_report(ends_[e], true, "")});
  }
  std::vector<char> covered(static_cast<std::size_t>(lumen_.count()), 0);
  auto cover = [&](const std::vector<std::int32_t>& path) {
    mark_balls(grid_, lumen_, path,
               [&](std::int32_t v) { return 1.5 * double(lumen_.depth_mm[v]) + h_; },
               [&](std::int32_t w, std::size_t) { covered[w] = 1; });
  };
  cover({root.voxel});
  for (const EndRecord& t : out.targets) cover(backtrack(out.paths, t.end.voxel));
  const std::vector<std::int32_t> order = farthest_first(out.geodesic, comps_.label[root.voxel]);
  constexpr int kMaxTips = 4096;
  int tips = 0;
  for (const std::int32_t v : order) {
    if (covered[v] || lumen_.near_border(v) || near_opening(v)) continue;
    if (++tips > kMaxTips) {
      report_.notes.push_back("more than 4096 blind tips: the search stopped there");
      break;
    }
    const std::vector<std::int32_t> path = backtrack(out.paths, v);
    cover(path);
    covered[v] = 1;
    DuctEnd e;
    e.kind = EndKind::Blind;
    e.voxel = v;
    e.position_mm = voxel_position(g_, lumen_, v);
    e.radius_mm = tip_radius(path);
    out.targets.push_back({e, end_report(e, true, "")});
  }
  return out;
}

// Without a given source: a first search from the widest opening (or, in a closed lumen, from
// the deepest voxel of the largest component) finds the ends; the source is the widest of them,
// and the search is run again from it when it is another one.
Search search_from_widest_end(const EndFinder& finder, const LumenVoxels& lumen, const LumenComponents& comps,
                              const ImageGeometry& g, CentrelineReport& report, DuctEnd& source) {
  const std::vector<DuctEnd>& ends = finder.openings();
  const std::size_t openings = ends.size();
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
  Search found = finder.search(root, root_opening);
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
    found = finder.search(source, -1);
    if (source.kind == EndKind::Blind) report.notes.push_back("the source is a blind tip (the widest end)");
  } else if (widest >= 0 && source.voxel >= 0) {
    // The ends stay those found; only the paths are rerun from the new source.
    Search again;
    finder.both_fields(source.voxel, again.paths, again.geodesic);
    for (std::size_t t = 0; t < found.targets.size(); ++t)
      if (static_cast<int>(t) != widest) again.targets.push_back(found.targets[t]);
    if (root_is_end) again.targets.push_back({root, end_report(root, true, "")});
    again.ignored = std::move(found.ignored);
    found = std::move(again);
    if (source.kind == EndKind::Blind) report.notes.push_back("the source is a blind tip (the widest end)");
  } else {
    source = root;
  }
  return found;
}

}  // namespace

CentrelineEndReport end_report(const DuctEnd& e, bool used, const std::string& note) {
  CentrelineEndReport r;
  r.kind = e.kind;
  r.position_mm = e.position_mm;
  r.radius_mm = e.radius_mm;
  r.used = used;
  r.note = note;
  return r;
}

FoundEnds find_source_and_ends(const DistanceGrid& grid, const LumenVoxels& lumen, const LumenComponents& comps,
                               const CentrelineOptions& options, const SurfaceMesh* mesh, int threads,
                               CentrelineReport& report) {
  const std::string& where = options.where;
  const EndFinder finder(grid, lumen, comps, options, mesh, threads, report);
  FoundEnds out;
  DuctEnd& source = out.source;
  Search found;
  if (options.source_mm) {
    source.kind = EndKind::Given;
    source.position_mm = *options.source_mm;
    source.voxel = finder.locate(*options.source_mm, "source");
    source.radius_mm = -grid.distance(source.position_mm, GridInterpolation::Trilinear);
    found = finder.search(source, -1);
  } else {
    found = search_from_widest_end(finder, lumen, comps, grid.geometry, report, source);
  }
  report.component_voxels = comps.voxels[comps.label[source.voxel]];
  out.paths = std::move(found.paths);
  out.geodesic = std::move(found.geodesic);
  out.targets = std::move(found.targets);
  out.ignored = std::move(found.ignored);
  std::vector<EndRecord>& targets = out.targets;
  for (std::size_t t = 0; t < options.targets_mm.size(); ++t) {
    const std::string field = "targets[" + std::to_string(t) + "]";
    DuctEnd e;
    e.kind = EndKind::Given;
    e.position_mm = options.targets_mm[t];
    e.voxel = finder.locate(e.position_mm, field);
    if ((e.position_mm - source.position_mm).norm() < 1e-9)
      fail(where, field, "point " + format_point(e.position_mm) + " mm coincides with the source: no branch to trace");
    e.radius_mm = -grid.distance(e.position_mm, GridInterpolation::Trilinear);
    if (!std::isfinite(out.paths.cost[e.voxel]))
      fail(where, field,
           "point " + format_point(e.position_mm) + " mm is not reachable from the source " +
               format_point(source.position_mm) + " mm: the lumen is disconnected between them");
    targets.push_back({e, end_report(e, true, "")});
  }
  if (targets.empty())
    fail(where, "distance",
         "the lumen connected to the source " + format_point(source.position_mm) +
             " mm has no other end: nothing to trace");
  // Longest first: the first path is the trunk plus its longest branch.
  const PathField& geodesic = out.geodesic;
  std::stable_sort(targets.begin(), targets.end(), [&](const EndRecord& a, const EndRecord& b) {
    return geodesic.cost[a.end.voxel] > geodesic.cost[b.end.voxel];
  });
  return out;
}

}  // namespace endoproto::centreline_steps
