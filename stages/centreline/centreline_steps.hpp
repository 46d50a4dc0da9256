// The steps of extract_centreline (its header states the method), in the order the data runs
// through them. Each takes what the previous ones made and can be called alone; all in LPS mm.
//
//   lumen voxels, components (lumen_voxels.hpp)
//     -> find_source_and_ends (find_ends.cpp): the source, the ends, the minimal path fields
//     -> join_paths_into_tree (path_tree.cpp): one voxel path per end, joined where it meets
//        an earlier one
//     -> centre_paths (centre_paths.cpp): smoothed, resampled, centred lines
//     -> finish_path_ends (path_ends.cpp): lines run to their openings, caps and blind tips
//     -> build_junctions (junctions.cpp): junctions slid to where a child leaves its parent,
//        spurious leaves pruned, forks bridged
//     -> split_into_segments, measure_branches (branch_radii.cpp): nodes, branches resampled at
//        the output step, inscribed radii
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "formats/centreline.hpp"
#include "formats/distance_grid.hpp"
#include "formats/mesh.hpp"
#include "stages/centreline/duct_ends.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "stages/centreline/lumen_voxels.hpp"
#include "stages/centreline/minimal_paths.hpp"
#include "stages/centreline/polyline_ops.hpp"

namespace endoproto::centreline_steps {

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

// Spacing of the centred lines: every voxel, at most every 0.5 mm (the default output step). Not
// tied to the output step: the same duct then gives the same line, and the same radii, at every
// step, the output points being a resampling of it.
inline double centring_step(const ImageGeometry& g) { return std::min(0.5, g.spacing_mm.minCoeff()); }

// LPS mm position of lumen voxel v.
inline Eigen::Vector3d voxel_position(const ImageGeometry& g, const LumenVoxels& lumen, std::int32_t v) {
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

// An end of the tree and what the report says of it.
struct EndRecord {
  DuctEnd end;
  CentrelineEndReport rep;
};

CentrelineEndReport end_report(const DuctEnd& e, bool used, const std::string& note);

// The source, the ends the tree runs to (longest geodesic path first) and the fields they were
// found with.
struct FoundEnds {
  DuctEnd source;
  PathField paths;     // weighted minimal paths from the source
  PathField geodesic;  // geodesic distances from the source
  std::vector<EndRecord> targets;
  std::vector<CentrelineEndReport> ignored;  // openings not used, for the report
};

// Step 2: the openings, the source (given, or the widest end) and the ends: the given targets,
// or every other opening and the blind tips. Throws FormatError for a source or target outside
// the lumen or not connected to the source, and for a lumen with no other end. Sets the
// report's component_voxels and notes.
FoundEnds find_source_and_ends(const DistanceGrid& grid, const LumenVoxels& lumen, const LumenComponents& comps,
                               const CentrelineOptions& options, const SurfaceMesh* mesh, int threads,
                               CentrelineReport& report);

// One branch of the tree while it is built.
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

// Step 3: the minimal path to every end, in the targets' order; a path joins the tree where it
// first enters the capture zone (0.5 R + 1 voxel) of an earlier one. An end already inside an
// earlier path's zone gets no path (its report says so).
std::vector<Path> join_paths_into_tree(const DistanceGrid& grid, const LumenVoxels& lumen, const PathField& field,
                                       std::vector<EndRecord>& targets);

// Step 4: each path's voxels smoothed, resampled every min(0.5 mm, voxel) and centred in its
// normal planes (centring.hpp), twice; sets line, scale_mm and fixed_first / fixed_last.
void centre_paths(const DistanceGrid& grid, const LumenVoxels& lumen, const DuctEnd& source,
                  const std::vector<EndRecord>& targets, int threads, std::vector<Path>& paths);

// Step 5: every line's ends: run to the border at an opening, to the plane at a cap, to the
// medial axis's end (or the crop plane) at a blind tip, eased onto the duct's axis at a given
// point. Blind tips that end inside their parent's sphere are dropped. `source_note` receives
// the source's note for the report.
void finish_path_ends(const DistanceGrid& grid, const DuctEnd& source, std::vector<EndRecord>& targets,
                      std::vector<Path>& paths, std::string& source_note, CentrelineReport& report);

// Step 6: junctions slid to where each child leaves its parent's line, leaves shorter than
// max(min_branch_length_mm, 2 junction radii) pruned, forks bridged (junction_point on both
// lines; a fork of branches side by side placed where their own distance ridges part), and inner
// points outside the lumen moved into it.
void build_junctions(const DistanceGrid& grid, double min_branch_length_mm, std::vector<EndRecord>& targets,
                     std::vector<Path>& paths, CentrelineReport& report);

// A branch of the output between two nodes, before resampling.
struct Segment {
  Polyline line;
  int start, end;
  bool flat_start = false, flat_end = false;
};

// Step 7a: the nodes (the source, one per junction, the ends) into `cl`, and the lines cut at
// the junctions into segments. Paths whose parent was dropped are dropped.
std::vector<Segment> split_into_segments(const DistanceGrid& grid, std::vector<Path>& paths,
                                         std::vector<EndRecord>& targets, Centreline& cl, CentrelineReport& report);

// Step 7b: each segment resampled at step_mm into a branch of `cl`, with the maximum inscribed
// sphere's radius at every point (finite and > 0 whatever the input); arcs and tangents set.
void measure_branches(const DistanceGrid& grid, const std::vector<Segment>& segments, double step_mm, int threads,
                      Centreline& cl);

}  // namespace endoproto::centreline_steps
