#include "stages/devoxelise/seeded_segment.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <queue>
#include <sstream>

#include "formats/error.hpp"
#include "stages/devoxelise/parallel.hpp"
#include "stages/devoxelise/segment.hpp"
#include "stages/devoxelise/signed_distance.hpp"

#include "stages/devoxelise/number_text.hpp"

namespace endoproto {

namespace {

using Index = std::int64_t;

std::string number(double v) { return number_text(v, 6); }

std::string seed_field(size_t n) { return "seeds[" + std::to_string(n) + "]"; }

std::string point_text(const Eigen::Vector3d& p) {
  // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "(" + std::string.
  std::string out = "(";
  out += number(p.x());
  out += ", ";
  out += number(p.y());
  out += ", ";
  out += number(p.z());
  out += ") mm";
  return out;
}

// The region of interest: a box of scan voxels, its own geometry and its smoothed intensities.
struct Roi {
  ImageGeometry g;
  std::array<Index, 3> begin{0, 0, 0};
  std::vector<float> I;  // smoothed by smooth_sigma_mm: the region's decisions
  std::vector<float> E;  // smoothed by edge_sigma_voxels: the edge's sub-voxel position
  Index nx = 0, ny = 0, nz = 0;
  Index index(Index i, Index j, Index k) const { return i + nx * (j + ny * k); }
  Eigen::Vector3d offset_mm(Index a, Index b) const {  // b - a, mm (orthonormal direction)
    const Index ai = a % nx, aj = (a / nx) % ny, ak = a / (nx * ny);
    const Index bi = b % nx, bj = (b / nx) % ny, bk = b / (nx * ny);
    return {double(bi - ai) * g.spacing_mm[0], double(bj - aj) * g.spacing_mm[1], double(bk - ak) * g.spacing_mm[2]};
  }
};

// 26 neighbour offsets of a ROI voxel and their lengths, mm.
struct Neighbours {
  std::array<std::array<int, 3>, 26> d{};
  std::array<double, 26> length{};
  explicit Neighbours(const Eigen::Vector3d& spacing) {
    int n = 0;
    for (int k = -1; k <= 1; ++k)
      for (int j = -1; j <= 1; ++j)
        for (int i = -1; i <= 1; ++i) {
          if (!i && !j && !k) continue;
          d[n] = {i, j, k};
          length[n] = Eigen::Vector3d(i * spacing[0], j * spacing[1], k * spacing[2]).norm();
          ++n;
        }
  }
};

// Calls f(neighbour index, neighbour number) for the in-box 26-neighbours of voxel v.
template <class F> void for_neighbours(const Roi& r, const Neighbours& nb, Index v, F&& f) {
  const Index i = v % r.nx, j = (v / r.nx) % r.ny, k = v / (r.nx * r.ny);
  for (int n = 0; n < 26; ++n) {
    const Index a = i + nb.d[n][0], b = j + nb.d[n][1], c = k + nb.d[n][2];
    if (a < 0 || b < 0 || c < 0 || a >= r.nx || b >= r.ny || c >= r.nz) continue;
    f(r.index(a, b, c), n);
  }
}

// Scan voxels of the seeds (nearest centre); refuses seeds outside the scan.
std::vector<std::array<Index, 3>> seed_voxels(const ImageGeometry& scan, const SeededSegmentOptions& o) {
  std::vector<std::array<Index, 3>> out;
  for (size_t s = 0; s < o.seeds_mm.size(); ++s) {
    const Eigen::Vector3d u = scan.index_from_world(o.seeds_mm[s]);
    std::array<Index, 3> v{};
    for (int a = 0; a < 3; ++a) {
      const double x = std::round(u[a]);
      if (!std::isfinite(u[a]) || x < 0 || x > double(scan.size[static_cast<size_t>(a)] - 1))
        fail(o.where, seed_field(s), point_text(o.seeds_mm[s]) + " lies outside the scan");
      v[static_cast<size_t>(a)] = static_cast<Index>(x);
    }
    out.push_back(v);
  }
  return out;
}

// The seeds' bounding box plus the margin, clipped to the scan; intensities copied and smoothed.
Roi crop_roi(const std::vector<float>& I, const ImageGeometry& scan, const std::vector<std::array<Index, 3>>& seeds,
             const SeededSegmentOptions& o) {
  Roi r;
  std::array<Index, 3> end{};
  for (int a = 0; a < 3; ++a) {
    const size_t A = static_cast<size_t>(a);
    Index lo = seeds[0][A], hi = seeds[0][A];
    for (const auto& s : seeds) lo = std::min(lo, s[A]), hi = std::max(hi, s[A]);
    const Index m = static_cast<Index>(std::ceil(o.margin_mm / scan.spacing_mm[a]));
    r.begin[A] = std::max<Index>(0, lo - m);
    end[A] = std::min<Index>(scan.size[A], hi + m + 1);
  }
  r.nx = end[0] - r.begin[0], r.ny = end[1] - r.begin[1], r.nz = end[2] - r.begin[2];
  r.g = scan;
  r.g.size = {r.nx, r.ny, r.nz};
  r.g.origin_mm = scan.world_from_index(Eigen::Vector3d(double(r.begin[0]), double(r.begin[1]), double(r.begin[2])));
  r.I.resize(static_cast<size_t>(r.nx * r.ny * r.nz));
  for (Index k = 0; k < r.nz; ++k)
    for (Index j = 0; j < r.ny; ++j) {
      const float* src = I.data() + scan.linear_index(r.begin[0], r.begin[1] + j, r.begin[2] + k);
      std::copy(src, src + r.nx, r.I.data() + r.index(0, j, k));
    }
  r.E = r.I;
  gaussian_smooth(r.I, r.g, o.smooth_sigma_mm, o.threads);
  gaussian_smooth(r.E, r.g, o.edge_sigma_voxels * r.g.spacing_mm.minCoeff(), o.threads);
  return r;
}

double median_of(std::vector<float>& v) {
  if (v.empty()) return 0.0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m), v.end());
  return v[m];
}

// Values of the ROI voxels whose distance to voxel c lies in [r0, r1] mm.
std::vector<float> shell_values(const Roi& r, const std::vector<float>& I, const std::array<Index, 3>& c, double r0,
                                double r1) {
  std::vector<float> out;
  Index e[3];
  for (int a = 0; a < 3; ++a) e[a] = static_cast<Index>(std::ceil(r1 / r.g.spacing_mm[a]));
  for (Index k = std::max<Index>(0, c[2] - e[2]); k <= std::min(r.nz - 1, c[2] + e[2]); ++k)
    for (Index j = std::max<Index>(0, c[1] - e[1]); j <= std::min(r.ny - 1, c[1] + e[1]); ++j)
      for (Index i = std::max<Index>(0, c[0] - e[0]); i <= std::min(r.nx - 1, c[0] + e[0]); ++i) {
        const double d = Eigen::Vector3d(double(i - c[0]) * r.g.spacing_mm[0], double(j - c[1]) * r.g.spacing_mm[1],
                                         double(k - c[2]) * r.g.spacing_mm[2])
                             .norm();
        if (d >= r0 && d <= r1) out.push_back(I[static_cast<size_t>(r.index(i, j, k))]);
      }
  return out;
}

// Step 1. Robust statistics of the seeds' neighbourhoods; each seed must be a bright lumen: its
// median above its surroundings' by 3 of its sigmas, and inside its window.
IntensityModel intensity_model(const Roi& r, const std::vector<std::array<Index, 3>>& local,
                               const SeededSegmentOptions& o) {
  IntensityModel m;
  std::vector<float> medians, sigmas, shells;
  const double ball = std::max(o.seed_radius_mm, r.g.spacing_mm.maxCoeff());
  m.window_given = o.window.has_value();
  if (o.window && (!((*o.window)[0] < (*o.window)[1]) || !std::isfinite((*o.window)[0]) || !std::isfinite((*o.window)[1])))
    fail(o.where, "window",
         "LO,HI must be finite with LO < HI, got " + number((*o.window)[0]) + "," + number((*o.window)[1]));
  for (size_t s = 0; s < local.size(); ++s) {
    SeedWindow w;
    std::vector<float> all = shell_values(r, r.I, local[s], 0.0, ball);
    std::vector<float> sh = shell_values(r, r.I, local[s], 4.0 * ball, 20.0);
    const double median_all = median_of(all);
    w.median = median_all;
    w.background = sh.empty() ? w.median : median_of(sh);
    for (auto& x : sh) x = std::fabs(x - static_cast<float>(w.background));
    const double sigma_around = 1.4826 * median_of(sh);
    // The ball may reach past the wall of a thin duct: its statistics are those of its voxels
    // brighter than half way to the background (the lumen's side of the half-maximum edge).
    std::vector<float> v;
    const float half = static_cast<float>(0.5 * (w.median + w.background));
    for (float x : all)
      if (x > half) v.push_back(x);
    if (v.size() * 4 < all.size()) v = all;
    w.median = median_of(v);
    {
      // The lumen's level for the half maximum, on the edge image: the 90th percentile, not the
      // median, which a thin duct's profile pulls down.
      std::vector<float> e = shell_values(r, r.E, local[s], 0.0, ball);
      const size_t q = std::min(e.size() - 1, e.size() * 9 / 10);
      std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>(q), e.end());
      w.peak = e[q];
    }
    for (auto& x : v) x = std::fabs(x - static_cast<float>(w.median));
    w.sigma = std::max(1.4826 * median_of(v), 1e-6 * std::fabs(w.median));
    const double contrast = w.median - w.background;  // of the trimmed voxels
    // A lumen: the median of all the neighbourhood above the surroundings' by 4 of the smaller
    // spread, the lumen's own (a thin duct's profile widens it) or the surroundings' (structure
    // widens that); a seed in the background has them equal.
    const double spread = std::min(w.sigma, std::max(sigma_around, 1e-6 * std::fabs(w.median)));
    if (!(median_all - w.background > 4.0 * spread))
      fail(o.where, seed_field(s),
           point_text(o.seeds_mm[s]) + " is in no bright lumen: the median intensity within " + number(ball) +
               " mm (" + number(median_all) + ") is not above its surroundings' (" + number(w.background) +
               ") by 4 x " + number(spread));
    // The window: a few sigmas of the seed's own voxels, and at least a fraction of the contrast
    // (a smoothed neighbourhood's spread understates the lumen's: flow, beam hardening).
    if (o.window) {
      w.lo = (*o.window)[0];
      w.hi = (*o.window)[1];
    } else {
      // The core stays on the lumen's side of the half-maximum edge (a thin duct's smoothed
      // profile widens sigma); the rim reaches the edge.
      w.lo = std::max(w.median - std::max(o.window_sigmas * w.sigma, o.window_contrast_low * contrast),
                      w.background + 0.6 * contrast);
      w.hi = w.median + std::max(o.window_sigmas_high * w.sigma, o.window_contrast_high * contrast);
    }
    w.edge = std::min(w.lo, 0.5 * (w.peak + w.background));
    if (w.median < w.lo || w.median > w.hi)
      fail(o.where, seed_field(s),
           point_text(o.seeds_mm[s]) + " is in no lumen of the window [" + number(w.lo) + ", " + number(w.hi) +
               "]: the median intensity around it is " + number(w.median));
    m.seeds.push_back(w);
    medians.push_back(static_cast<float>(w.median));
    sigmas.push_back(static_cast<float>(w.sigma));
    shells.push_back(static_cast<float>(w.background));
  }
  m.median = median_of(medians);
  m.sigma = median_of(sigmas);
  m.background = median_of(shells);
  m.lo = m.seeds[0].lo, m.hi = m.seeds[0].hi, m.edge = m.seeds[0].edge;
  for (const auto& w : m.seeds) m.lo = std::min(m.lo, w.lo), m.hi = std::max(m.hi, w.hi), m.edge = std::min(m.edge, w.edge);
  return m;
}

// Step 2. Core window mask and inscribed radius D (mm; 0 outside the window).
std::vector<float> inscribed_radius(const Roi& r, const IntensityModel& m, std::vector<std::uint8_t>& window,
                                    int threads) {
  window.assign(r.I.size(), 0);
  for (size_t n = 0; n < r.I.size(); ++n) window[n] = r.I[n] >= m.lo && r.I[n] <= m.hi;  // the union
  std::vector<float> d = signed_edt(window, r.g, threads);
  for (size_t n = 0; n < d.size(); ++n) d[n] = window[n] ? std::min(-d[n], 1e6f) : 0.0f;
  return d;
}

// Step 3. One front from the source with cost 1 / (D^2 + eps) per mm, until every other seed
// is settled; the paths back from each, as ROI voxel chains from the seed to the source.
std::vector<std::vector<Index>> minimal_paths(const Roi& r, const std::vector<float>& D,
                                              const std::vector<Index>& seeds) {
  const Neighbours nb(r.g.spacing_mm);
  const double h = r.g.spacing_mm.minCoeff();
  const double eps = 0.25 * h * h;
  const size_t N = r.I.size();
  // D is capped at 1.2 x the largest radius found at a seed (its largest D within 2 voxels): a
  // structure thicker than the duct that touches it (a vertebral body against the aorta) must
  // not draw the path through itself.
  float cap = 0.0f;
  for (Index s : seeds) {
    const Index si = s % r.nx, sj = (s / r.nx) % r.ny, sk = s / (r.nx * r.ny);
    for (Index k = std::max<Index>(0, sk - 2); k <= std::min(r.nz - 1, sk + 2); ++k)
      for (Index j = std::max<Index>(0, sj - 2); j <= std::min(r.ny - 1, sj + 2); ++j)
        for (Index i = std::max<Index>(0, si - 2); i <= std::min(r.nx - 1, si + 2); ++i)
          cap = std::max(cap, D[static_cast<size_t>(r.index(i, j, k))]);
  }
  cap = std::max(1.2f * cap, static_cast<float>(h));
  std::vector<float> cost(N);
  for (size_t n = 0; n < N; ++n) {
    const double d = std::min(D[n], cap);
    cost[n] = static_cast<float>(1.0 / (d * d + eps));
  }
  std::vector<float> dist(N, std::numeric_limits<float>::infinity());
  std::vector<std::int8_t> from(N, -1);  // neighbour number the best step came through
  std::vector<std::uint8_t> done(N, 0);
  using Item = std::pair<float, Index>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  dist[static_cast<size_t>(seeds[0])] = 0.0f;
  heap.push({0.0f, seeds[0]});
  size_t left = 0;
  std::vector<std::uint8_t> target(N, 0);
  for (size_t s = 1; s < seeds.size(); ++s)
    if (!target[static_cast<size_t>(seeds[s])] && seeds[s] != seeds[0]) target[static_cast<size_t>(seeds[s])] = 1, ++left;
  while (!heap.empty() && left > 0) {
    const float dv = heap.top().first;  // plain variables: the lambda below captures dv
    const Index v = heap.top().second;
    heap.pop();
    if (done[static_cast<size_t>(v)]) continue;
    done[static_cast<size_t>(v)] = 1;
    if (target[static_cast<size_t>(v)]) --left;
    const float cv = cost[static_cast<size_t>(v)];
    for_neighbours(r, nb, v, [&](Index w, int n) {
      if (done[static_cast<size_t>(w)]) return;
      const float dw = dv + static_cast<float>(nb.length[n]) * 0.5f * (cv + cost[static_cast<size_t>(w)]);
      if (dw < dist[static_cast<size_t>(w)]) {
        dist[static_cast<size_t>(w)] = dw;
        from[static_cast<size_t>(w)] = static_cast<std::int8_t>(n);
        heap.push({dw, w});
      }
    });
  }
  std::vector<std::vector<Index>> paths;
  for (size_t s = 1; s < seeds.size(); ++s) {
    std::vector<Index> p{seeds[s]};
    for (Index v = seeds[s]; v != seeds[0];) {
      const int n = from[static_cast<size_t>(v)];
      const Index i = v % r.nx - nb.d[n][0], j = (v / r.nx) % r.ny - nb.d[n][1], k = v / (r.nx * r.ny) - nb.d[n][2];
      v = r.index(i, j, k);
      p.push_back(v);
    }
    paths.push_back(std::move(p));
  }
  return paths;
}

// A point of the duct's path: ROI voxel and local lumen radius, mm.
struct PathPoint {
  Index voxel = 0;
  double radius_mm = 0.0;
  double lo = 0.0, hi = 0.0, edge = 0.0;        // local window and edge level
  bool end = false;                              // an end seed of the duct
  Eigen::Vector3d outward = Eigen::Vector3d::Zero();  // at an end: unit vector out of the duct
};

// Unit vector from the path point about 5 mm along `path` from its start to the start.
Eigen::Vector3d end_direction(const Roi& r, const std::vector<Index>& path) {
  double arc = 0.0;
  size_t q = 1;
  for (; q + 1 < path.size() && arc < 5.0; ++q) arc += r.offset_mm(path[q - 1], path[q]).norm();
  const Eigen::Vector3d u = r.offset_mm(path[std::min(q, path.size() - 1)], path[0]);
  return u.norm() > 0 ? Eigen::Vector3d(u.normalized()) : Eigen::Vector3d::Zero();
}

// Marks the duct's ends: a target seed no other path passes within its radius of, and the
// source unless its paths leave it in opposite directions (a source in the middle of the duct).
void mark_ends(const Roi& r, const std::vector<std::vector<Index>>& paths, std::vector<PathPoint>& points,
               const std::vector<size_t>& first_point) {
  Eigen::Vector3d in_sum = Eigen::Vector3d::Zero();
  bool source_end = true;
  std::vector<Eigen::Vector3d> leave;
  for (size_t p = 0; p < paths.size(); ++p) {
    std::vector<Index> back(paths[p].rbegin(), paths[p].rend());
    const Eigen::Vector3d u = -end_direction(r, back);  // direction the path leaves the source in
    for (const auto& w : leave) source_end &= w.dot(u) >= 0.0;
    leave.push_back(u);
    in_sum += u;
    // A seed whose voxel an earlier path holds lies on the duct, not at an end.
    if (first_point[p] >= points.size() || points[first_point[p]].voxel != paths[p][0]) continue;
    PathPoint& seed = points[first_point[p]];
    bool end = true;
    for (size_t o = 0; o < paths.size() && end; ++o)
      if (o != p)
        for (Index v : paths[o]) {
          if (r.offset_mm(v, seed.voxel).norm() <= seed.radius_mm) end = false;
          if (!end) break;
        }
    seed.end = end;
    seed.outward = end_direction(r, paths[p]);
  }
  for (auto& pt : points)
    if (pt.voxel == paths[0].back() && source_end && in_sum.norm() > 0) pt.end = true, pt.outward = -in_sum.normalized();
}

// Step 4a. The paths' points, each voxel once (the first path's), with the window and edge of
// its two nearest seeds weighted by inverse distance. Refuses a path that leaves the window for
// more than 5 mm: no lumen joins the seeds.
std::vector<PathPoint> path_points(const Roi& r, const std::vector<std::uint8_t>& window,
                                   const std::vector<std::vector<Index>>& paths, const std::vector<Index>& seeds,
                                   const SeededSegmentOptions& o, SeededSegmentReport& rep,
                                   std::vector<size_t>& first_point) {
  const IntensityModel& m = rep.model;
  std::vector<PathPoint> out;
  std::vector<std::uint8_t> taken(r.I.size(), 0);
  for (size_t p = 0; p < paths.size(); ++p) {
    const auto& path = paths[p];
    double outside = 0.0;
    for (size_t q = 1; q < path.size(); ++q) {
      const double step = r.offset_mm(path[q - 1], path[q]).norm();
      rep.path_length_mm += step;
      if (!window[static_cast<size_t>(path[q])] || !window[static_cast<size_t>(path[q - 1])]) outside += step;
    }
    if (outside > 5.0)
      fail(o.where, seed_field(p + 1),
           "no lumen within the window [" + number(m.lo) + ", " + number(m.hi) + "] joins " +
               point_text(o.seeds_mm[p + 1]) + " to seeds[0]: the best path leaves it for " + number(outside) + " mm");
    first_point.push_back(out.size());
    for (Index v : path) {
      if (taken[static_cast<size_t>(v)]) continue;
      taken[static_cast<size_t>(v)] = 1;
      PathPoint pt;
      pt.voxel = v;
      size_t a = 0, b = 0;  // nearest and second nearest seed
      double da = std::numeric_limits<double>::infinity(), db = da;
      for (size_t s = 0; s < seeds.size(); ++s) {
        const double d = r.offset_mm(seeds[s], v).norm();
        if (d < da) b = a, db = da, a = s, da = d;
        else if (d < db) b = s, db = d;
      }
      const double wa = std::isfinite(db) ? db / (da + db) : 1.0, wb = 1.0 - wa;
      const SeedWindow &A = m.seeds[a], &B = m.seeds[std::isfinite(db) ? b : a];
      pt.lo = wa * A.lo + wb * B.lo;
      pt.hi = wa * A.hi + wb * B.hi;
      pt.edge = wa * A.edge + wb * B.edge;
      out.push_back(pt);
    }
  }
  rep.path_voxels = static_cast<Index>(out.size());
  return out;
}

// Step 4b. The local radius: D along each path, median-filtered over +-5 mm of arc (paths are
// chains of the points in their order).
void path_radii(const Roi& r, const std::vector<float>& D, std::vector<PathPoint>& points, SeededSegmentReport& rep) {
  const double floor = 0.5 * r.g.spacing_mm.minCoeff();
  std::vector<double> arc(points.size(), 0.0);
  for (size_t q = 1; q < points.size(); ++q) {
    const double step = r.offset_mm(points[q - 1].voxel, points[q].voxel).norm();
    arc[q] = arc[q - 1] + (step <= 2.0 * r.g.spacing_mm.maxCoeff() ? step : 1e9);  // a new path starts
  }
  size_t a = 0, b = 0;
  std::vector<float> radii;
  for (size_t q = 0; q < points.size(); ++q) {
    while (arc[q] - arc[a] > 5.0) ++a;
    if (b < q) b = q;
    while (b + 1 < points.size() && arc[b + 1] - arc[q] <= 5.0) ++b;
    std::vector<float> v;
    for (size_t t = a; t <= b; ++t) v.push_back(D[static_cast<size_t>(points[t].voxel)]);
    points[q].radius_mm = std::max(median_of(v), floor);
    radii.push_back(static_cast<float>(points[q].radius_mm));
  }
  rep.radius_min_mm = *std::min_element(radii.begin(), radii.end());
  rep.radius_max_mm = *std::max_element(radii.begin(), radii.end());
  rep.radius_median_mm = median_of(radii);
}

// Step 4c. The window of each voxel's nearest path point, and the inscribed radius in it.
std::vector<float> local_window(const Roi& r, const std::vector<PathPoint>& path,
                                const std::vector<std::int32_t>& label, std::vector<std::uint8_t>& window, int threads) {
  for (size_t n = 0; n < r.I.size(); ++n) {
    const PathPoint& p = path[static_cast<size_t>(label[n])];
    window[n] = r.I[n] >= p.lo && r.I[n] <= p.hi;
  }
  std::vector<float> d = signed_edt(window, r.g, threads);
  for (size_t n = 0; n < d.size(); ++n) d[n] = window[n] ? std::min(-d[n], 1e6f) : 0.0f;
  return d;
}

// Nearest path point of every ROI voxel: a front from the path in which each voxel takes the
// site of the neighbour whose site is nearest to it, in order of that Euclidean distance (the
// vector propagation of a Voronoi diagram; exact but for rare ties, and right for anisotropic
// voxels, where counting steps is not).
std::vector<std::int32_t> nearest_path_point(const Roi& r, const std::vector<PathPoint>& path) {
  const Neighbours nb(r.g.spacing_mm);
  std::vector<std::int32_t> label(r.I.size(), -1);
  std::vector<float> best(r.I.size(), std::numeric_limits<float>::infinity());
  using Item = std::pair<float, Index>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  for (size_t p = 0; p < path.size(); ++p) {
    label[static_cast<size_t>(path[p].voxel)] = static_cast<std::int32_t>(p);
    best[static_cast<size_t>(path[p].voxel)] = 0.0f;
    heap.push({0.0f, path[p].voxel});
  }
  std::vector<std::uint8_t> done(r.I.size(), 0);
  while (!heap.empty()) {
    const Index v = heap.top().second;
    heap.pop();
    if (done[static_cast<size_t>(v)]) continue;
    done[static_cast<size_t>(v)] = 1;
    const std::int32_t l = label[static_cast<size_t>(v)];
    const Index site = path[static_cast<size_t>(l)].voxel;
    for_neighbours(r, nb, v, [&](Index w, int) {
      if (done[static_cast<size_t>(w)]) return;
      const float d = static_cast<float>(r.offset_mm(site, w).norm());
      if (d < best[static_cast<size_t>(w)]) {
        best[static_cast<size_t>(w)] = d;
        label[static_cast<size_t>(w)] = l;
        heap.push({d, w});
      }
    });
  }
  return label;
}

// Step 5b. The window's opening by balls whose radius follows the path's local radius
// (opening_factor x radius, in steps of half a voxel): the union of the balls B(c, r(c)) with
// D(c) >= r(c), one exact distance transform per radius step.
std::vector<std::uint8_t> radius_opening(const Roi& r, const std::vector<float>& D,
                                         const std::vector<std::uint8_t>& window, const std::vector<PathPoint>& path,
                                         const std::vector<std::int32_t>& label, const SeededSegmentOptions& o) {
  const double step = 0.5 * r.g.spacing_mm.minCoeff();
  std::vector<int> level(path.size());
  int top = 0;
  for (size_t p = 0; p < path.size(); ++p) {
    level[p] = static_cast<int>(std::floor(o.opening_factor * path[p].radius_mm / step));
    top = std::max(top, level[p]);
  }
  std::vector<std::uint8_t> covered(window.size(), 0);
  std::vector<std::uint8_t> centre(window.size());
  for (int q = 0; q <= top; ++q) {
    const double rq = q * step;
    bool any = false;
    for (size_t n = 0; n < window.size(); ++n) {
      centre[n] = window[n] && label[n] >= 0 && level[static_cast<size_t>(label[n])] == q && D[n] >= rq;
      any |= centre[n] != 0;
    }
    if (!any) continue;
    if (q == 0) {
      for (size_t n = 0; n < window.size(); ++n) covered[n] |= centre[n];
      continue;
    }
    const std::vector<float> e = signed_edt(centre, r.g, o.threads);
    for (size_t n = 0; n < window.size(); ++n) covered[n] |= window[n] && (centre[n] || e[n] < rq);
  }
  return covered;
}

// Steps 5 and 6: the core region grown from the path through the opened window within the
// radius bound, then its rim downhill into [edge, lo). 1 = core, 2 = rim, 0 = out.
std::vector<std::uint8_t> grow_lumen(const Roi& r, const IntensityModel& m, const std::vector<std::uint8_t>& opened,
                                     const std::vector<PathPoint>& path, const std::vector<std::int32_t>& label,
                                     const SeededSegmentOptions& o, SeededSegmentReport& rep) {
  const Neighbours nb(r.g.spacing_mm);
  const double h = r.g.spacing_mm.maxCoeff();
  auto within_bound = [&](Index v) {
    const PathPoint& p = path[static_cast<size_t>(label[static_cast<size_t>(v)])];
    const Eigen::Vector3d d = r.offset_mm(p.voxel, v);
    // Beyond an end seed the duct closes in a half ball of its radius.
    if (p.end && d.dot(p.outward) > 0.0) return d.norm() <= p.radius_mm;
    return d.norm() <= o.radius_factor * p.radius_mm + h;
  };
  std::vector<std::uint8_t> region(r.I.size(), 0);
  std::deque<Index> queue;
  for (const auto& p : path) {
    if (region[static_cast<size_t>(p.voxel)]) continue;
    region[static_cast<size_t>(p.voxel)] = 1;
    queue.push_back(p.voxel);
  }
  std::vector<Index> core;
  while (!queue.empty()) {
    const Index v = queue.front();
    queue.pop_front();
    core.push_back(v);
    for_neighbours(r, nb, v, [&](Index w, int) {
      if (region[static_cast<size_t>(w)] || !opened[static_cast<size_t>(w)] || !within_bound(w)) return;
      region[static_cast<size_t>(w)] = 1;
      queue.push_back(w);
    });
  }
  rep.core_voxels = static_cast<Index>(core.size());
  // The rim: each voxel remembers the core voxel it came from, to bound its depth.
  std::vector<Index> origin(r.I.size(), -1);
  for (Index v : core) origin[static_cast<size_t>(v)] = v, queue.push_back(v);
  const float tol = static_cast<float>(0.25 * m.sigma);
  while (!queue.empty()) {
    const Index v = queue.front();
    queue.pop_front();
    const float iv = r.I[static_cast<size_t>(v)];
    for_neighbours(r, nb, v, [&](Index w, int) {
      const float iw = r.I[static_cast<size_t>(w)];
      const PathPoint& p = path[static_cast<size_t>(label[static_cast<size_t>(w)])];
      if (region[static_cast<size_t>(w)] || !(r.E[static_cast<size_t>(w)] > p.edge) || iw >= p.lo || iw > iv + tol)
        return;
      const Index c = origin[static_cast<size_t>(v)];
      if (r.offset_mm(c, w).norm() > o.edge_band_mm || !within_bound(w)) return;
      region[static_cast<size_t>(w)] = 2;
      origin[static_cast<size_t>(w)] = c;
      queue.push_back(w);
      ++rep.edge_voxels;
    });
  }
  return region;
}

// Step 7. A short curvature flow: the region's signed distance, Gaussian-smoothed over
// smooth_region_mm, thresholded at zero (the linear-diffusion step of a mean-curvature motion,
// as in Merriman-Bence-Osher). It removes specks, threads and handles thinner than about that
// on the rim, which the voxel rules leave; the path stays inside.
void smooth_region(const Roi& r, std::vector<std::uint8_t>& region, const std::vector<PathPoint>& path,
                   const std::vector<std::int32_t>& label, const SeededSegmentOptions& o) {
  if (!(o.smooth_region_mm > 0.0)) return;
  std::vector<std::uint8_t> inside(region.size());
  for (size_t n = 0; n < region.size(); ++n) inside[n] = region[n] != 0;
  std::vector<float> d = signed_edt(inside, r.g, o.threads);
  for (auto& x : d) x = std::clamp(x, -10.0f, 10.0f);
  gaussian_smooth(d, r.g, o.smooth_region_mm, o.threads);
  // Thresholded at sigma^2 / (2 R), R the local radius: the flow's shrinking of a tube of that
  // radius, which would otherwise bias a thin duct's edge inwards.
  const double s2 = o.smooth_region_mm * o.smooth_region_mm;
  for (size_t n = 0; n < region.size(); ++n) {
    const float shift = static_cast<float>(s2 / (2.0 * path[static_cast<size_t>(label[n])].radius_mm));
    region[n] = d[n] < shift ? std::max<std::uint8_t>(region[n], 1) : 0;
  }
  for (const auto& p : path) region[static_cast<size_t>(p.voxel)] = std::max<std::uint8_t>(region[static_cast<size_t>(p.voxel)], 1);
}

// Step 8. The signed field on the scan grid (see the header), with each voxel's local edge.
std::vector<float> lumen_field(const std::vector<float>& raw, const ImageGeometry& scan, const Roi& r,
                               const std::vector<std::uint8_t>& region, const std::vector<PathPoint>& path,
                               const std::vector<std::int32_t>& label, const IntensityModel& m) {
  const float floor = static_cast<float>(1e-3 * std::max(m.sigma, 1e-6));
  std::vector<float> phi(raw.size());
  const float edge0 = static_cast<float>(m.edge);
  for (size_t n = 0; n < raw.size(); ++n) phi[n] = std::max(std::fabs(raw[n] - edge0), floor);
  for (Index k = 0; k < r.nz; ++k)
    for (Index j = 0; j < r.ny; ++j)
      for (Index i = 0; i < r.nx; ++i) {
        const size_t q = static_cast<size_t>(r.index(i, j, k));
        const float d = static_cast<float>(path[static_cast<size_t>(label[q])].edge) - r.E[q];
        float& out = phi[static_cast<size_t>(scan.linear_index(r.begin[0] + i, r.begin[1] + j, r.begin[2] + k))];
        out = region[q] ? std::min(d, -floor) : std::max(std::fabs(d), floor);
      }
  return phi;
}

}  // namespace

std::vector<float> seeded_lumen_field(const std::vector<float>& intensities, const ImageGeometry& scan,
                                      const SeededSegmentOptions& options, SeededSegmentReport* report) {
  SeededSegmentReport local_report;
  SeededSegmentReport& rep = report ? *report : local_report;
  rep = SeededSegmentReport{};
  if (options.seeds_mm.size() < 2)
    fail(options.where, "seeds", "needs two or more points, got " + std::to_string(options.seeds_mm.size()));
  const auto voxels = seed_voxels(scan, options);
  const Roi r = crop_roi(intensities, scan, voxels, options);
  rep.roi_begin = r.begin;
  rep.roi_size = {r.nx, r.ny, r.nz};
  std::vector<std::array<Index, 3>> local;
  std::vector<Index> seeds;
  for (const auto& v : voxels) {
    local.push_back({v[0] - r.begin[0], v[1] - r.begin[1], v[2] - r.begin[2]});
    seeds.push_back(r.index(local.back()[0], local.back()[1], local.back()[2]));
  }
  rep.model = intensity_model(r, local, options);
  std::vector<std::uint8_t> window;
  const std::vector<float> D = inscribed_radius(r, rep.model, window, options.threads);
  for (auto w : window) rep.window_voxels += w;
  const auto paths = minimal_paths(r, D, seeds);
  std::vector<size_t> first_point;
  std::vector<PathPoint> path = path_points(r, window, paths, seeds, options, rep, first_point);
  const std::vector<std::int32_t> label = nearest_path_point(r, path);
  const std::vector<float> D_local = local_window(r, path, label, window, options.threads);
  path_radii(r, D_local, path, rep);
  mark_ends(r, paths, path, first_point);
  const std::vector<std::uint8_t> opened = radius_opening(r, D_local, window, path, label, options);
  std::vector<std::uint8_t> region = grow_lumen(r, rep.model, opened, path, label, options, rep);
  smooth_region(r, region, path, label, options);
  return lumen_field(intensities, scan, r, region, path, label, rep.model);
}

}  // namespace endoproto
