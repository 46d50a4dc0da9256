#include "stages/devoxelise/surface_distance.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <limits>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "formats/error.hpp"
#include "formats/limits.hpp"
#include "stages/devoxelise/number_text.hpp"
#include "stages/devoxelise/narrow_band.hpp"
#include "stages/devoxelise/signed_distance.hpp"
#include "stages/devoxelise/winding_number.hpp"

namespace endoproto {

namespace {

std::string number(double v) { return number_text(v, 6); }

// Largest distance of `points` from their best-fit plane, over their mean distance from their
// centroid: 0 for a flat loop or patch.
double flatness(const std::vector<Eigen::Vector3d>& points) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : points) c += p;
  c /= static_cast<double>(points.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double radius = 0.0;
  for (const auto& p : points) {
    cov += (p - c) * (p - c).transpose();
    radius += (p - c).norm();
  }
  radius /= static_cast<double>(points.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Eigen::Vector3d n = es.eigenvectors().col(0);  // smallest eigenvalue: the plane's normal
  double off = 0.0;
  for (const auto& p : points) off = std::max(off, std::abs((p - c).dot(n)));
  return radius > 0.0 ? off / radius : 1.0;
}

constexpr double kFlat = 0.1;
// A loop of fewer edges is a hole or a crack in the wall, not the opening of a duct.
constexpr std::size_t kMinCapEdges = 6;
// A hole of at most this many edges is patched by a fan; a longer loop that is not flat (a seam
// left unwelded, a torn wall) is left open: a fan across it could cut through the lumen, and the
// winding number tells the sides apart without it.
constexpr std::size_t kMaxPatchEdges = 12;

// The model's own face groups: the flat ones, but the largest, are caps.
void label_groups(SurfaceMesh& m, SurfaceModelReport& rep) {
  std::map<std::int32_t, std::vector<std::size_t>> faces_of;
  for (std::size_t f = 0; f < m.faces.size(); ++f) faces_of[m.face_groups[f]].push_back(f);
  std::int32_t largest = faces_of.begin()->first;
  for (const auto& [g, fs] : faces_of)
    if (fs.size() > faces_of[largest].size()) largest = g;
  m.face_labels.assign(m.faces.size(), 0);
  for (const auto& [g, fs] : faces_of) {
    if (g == largest || faces_of.size() < 2) continue;
    std::vector<Eigen::Vector3d> pts;
    for (std::size_t f : fs)
      for (int k = 0; k < 3; ++k) pts.push_back(m.vertices[static_cast<std::size_t>(m.faces[f][k])]);
    if (flatness(pts) > kFlat) continue;
    ++rep.cap_groups;
    for (std::size_t f : fs) m.face_labels[f] = 1;
  }
}

struct PairHash {
  std::size_t operator()(const std::pair<std::int32_t, std::int32_t>& e) const {
    return std::hash<std::int64_t>()((std::int64_t{e.first} << 32) ^ std::uint32_t(e.second));
  }
};

// Boundary loops in the faces' direction: the cap face over edge a->b runs b->a.
std::vector<std::vector<std::int32_t>> boundary_loops(const SurfaceMesh& m) {
  std::unordered_map<std::pair<std::int32_t, std::int32_t>, int, PairHash> uses;
  uses.reserve(m.faces.size() * 3);
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = f[k], b = f[(k + 1) % 3];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  std::unordered_multimap<std::int32_t, std::int32_t> next;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = f[k], b = f[(k + 1) % 3];
      if (uses[{std::min(a, b), std::max(a, b)}] == 1) next.emplace(a, b);
    }
  std::vector<std::vector<std::int32_t>> loops;
  while (!next.empty()) {
    auto it = next.begin();
    const std::int32_t start = it->first;
    std::vector<std::int32_t> loop{start};
    std::int32_t at = it->second;
    next.erase(it);
    while (at != start) {
      loop.push_back(at);
      const auto n = next.find(at);
      if (n == next.end()) break;  // a broken (non-manifold) boundary: leave it open
      at = n->second;
      next.erase(n);
    }
    if (at == start && loop.size() >= 3) loops.push_back(std::move(loop));
  }
  return loops;
}

}  // namespace

void close_model(SurfaceMesh& m, SurfaceModelReport& rep) {
  if (!m.face_groups.empty() && m.face_labels.empty()) label_groups(m, rep);
  const bool labelled = !m.face_labels.empty();
  const auto loops = boundary_loops(m);
  rep.boundary_loops = static_cast<std::int64_t>(loops.size());
  for (const auto& loop : loops) {
    std::vector<Eigen::Vector3d> pts;
    for (std::int32_t v : loop) pts.push_back(m.vertices[static_cast<std::size_t>(v)]);
    const bool flat = loop.size() >= kMinCapEdges && flatness(pts) <= kFlat;
    if (!flat && loop.size() > kMaxPatchEdges) {
      ++rep.loops_left_open;
      continue;
    }
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : pts) c += p;
    const auto centre = static_cast<std::int32_t>(m.vertices.size());
    m.vertices.push_back(c / static_cast<double>(pts.size()));
    if (!m.vertex_normals.empty()) m.vertex_normals.push_back(Eigen::Vector3d::Zero());
    for (std::size_t i = 0; i < loop.size(); ++i) {
      m.faces.push_back({loop[(i + 1) % loop.size()], loop[i], centre});
      if (labelled || flat) {
        m.face_labels.resize(m.faces.size() - 1, 0);
        m.face_labels.push_back(flat ? 1 : 0);
      }
      if (!m.face_groups.empty()) m.face_groups.push_back(-1);
    }
    ++(flat ? rep.loops_capped : rep.loops_closed);
  }
  if (!m.face_labels.empty()) m.face_labels.resize(m.faces.size(), 0);
}

namespace {

// Grid points not in the band, as runs along i, joined into 6-connected regions (union-find
// over runs); each region takes the side of the winding number at one of its points.
struct Runs {
  std::vector<std::int64_t> row, begin, end;  // [begin, end) along i in row j + ny k
  std::vector<std::int64_t> parent;
  std::int64_t find(std::int64_t r) {
    while (parent[static_cast<std::size_t>(r)] != r) {
      parent[static_cast<std::size_t>(r)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(r)])];
      r = parent[static_cast<std::size_t>(r)];
    }
    return r;
  }
  void unite(std::int64_t a, std::int64_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
  }
};

void sign_outer_regions(const ImageGeometry& G, std::vector<std::uint8_t>& cls, const WindingNumber& wn,
                        SurfaceModelReport& rep) {
  const std::int64_t nx = G.size[0], rows = G.size[1] * G.size[2];
  Runs r;
  std::vector<std::int64_t> row_first(static_cast<std::size_t>(rows + 1), 0);
  for (std::int64_t row = 0; row < rows; ++row) {
    row_first[static_cast<std::size_t>(row)] = static_cast<std::int64_t>(r.row.size());
    const std::uint8_t* c = cls.data() + row * nx;
    for (std::int64_t i = 0; i < nx;) {
      if (c[i] & kGridExact) {
        ++i;
        continue;
      }
      const std::int64_t b = i;
      while (i < nx && !(c[i] & kGridExact)) ++i;
      r.row.push_back(row);
      r.begin.push_back(b);
      r.end.push_back(i);
    }
  }
  row_first[static_cast<std::size_t>(rows)] = static_cast<std::int64_t>(r.row.size());
  r.parent.resize(r.row.size());
  std::iota(r.parent.begin(), r.parent.end(), 0);
  auto join_rows = [&](std::int64_t a, std::int64_t b) {  // overlapping runs of two rows
    std::int64_t p = row_first[static_cast<std::size_t>(a)], q = row_first[static_cast<std::size_t>(b)];
    const std::int64_t pe = row_first[static_cast<std::size_t>(a + 1)], qe = row_first[static_cast<std::size_t>(b + 1)];
    while (p < pe && q < qe) {
      const auto P = static_cast<std::size_t>(p), Q = static_cast<std::size_t>(q);
      if (r.begin[P] < r.end[Q] && r.begin[Q] < r.end[P]) r.unite(p, q);
      if (r.end[P] < r.end[Q]) ++p;
      else ++q;
    }
  };
  const std::int64_t ny = G.size[1];
  for (std::int64_t row = 0; row < rows; ++row) {
    if (row % ny > 0) join_rows(row, row - 1);
    if (row >= ny) join_rows(row, row - ny);
  }
  // One winding number per region, at its first run's first point.
  std::unordered_map<std::int64_t, bool> inside_of;
  const Eigen::Matrix3d A = G.world_from_index_linear();
  for (std::size_t k = 0; k < r.row.size(); ++k) {
    const std::int64_t root = r.find(static_cast<std::int64_t>(k));
    auto it = inside_of.find(root);
    if (it == inside_of.end()) {
      const std::int64_t row = r.row[k];
      const Eigen::Vector3d p =
          G.origin_mm + A * Eigen::Vector3d(double(r.begin[k]), double(row % ny), double(row / ny));
      const bool inside = wn.at(p) > 0.5;
      it = inside_of.emplace(root, inside).first;
      ++rep.outer_regions;
      rep.inside_regions += inside;
    }
    if (it->second)
      for (std::int64_t i = r.begin[k]; i < r.end[k]; ++i) cls[static_cast<std::size_t>(r.row[k] * nx + i)] |= kGridInside;
  }
}

// Drops the closed connected pieces (faces sharing vertices, no boundary edge) but the one that
// encloses the largest volume, as the scan path keeps one lumen component: they are other ducts
// or debris. Open pieces stay (they may be parts of one torn wall, which the winding number reads
// as a whole). Returns how many pieces were dropped.
std::int64_t keep_largest_piece(SurfaceMesh& m) {
  std::vector<std::int32_t> parent(m.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::int32_t v) {
    while (parent[static_cast<std::size_t>(v)] != v)
      v = parent[static_cast<std::size_t>(v)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
    return v;
  };
  for (const auto& f : m.faces)
    for (int k = 1; k < 3; ++k) {
      const std::int32_t a = find(f[0]), b = find(f[k]);
      if (a != b) parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
    }
  std::unordered_map<std::pair<std::int32_t, std::int32_t>, int, PairHash> uses;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) ++uses[std::minmax(f[k], f[(k + 1) % 3])];
  std::unordered_map<std::int32_t, double> volume;
  std::unordered_map<std::int32_t, bool> open;
  for (const auto& f : m.faces) {
    const std::int32_t root = find(f[0]);
    volume[root] += m.vertices[static_cast<std::size_t>(f[0])].dot(
                        m.vertices[static_cast<std::size_t>(f[1])].cross(m.vertices[static_cast<std::size_t>(f[2])])) / 6.0;
    for (int k = 0; k < 3; ++k) open[root] = open[root] || uses[std::minmax(f[k], f[(k + 1) % 3])] != 2;
  }
  std::int32_t best = -1;
  for (const auto& [root, v] : volume)
    if (best < 0 || std::abs(v) > std::abs(volume[best])) best = root;
  std::int64_t dropped = 0;
  for (const auto& [root, v] : volume) dropped += !open[root] && root != best;
  if (dropped == 0) return 0;
  std::size_t out = 0;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const std::int32_t root = find(m.faces[f][0]);
    if (!open[root] && root != best) continue;
    m.faces[out] = m.faces[f];
    if (!m.face_labels.empty()) m.face_labels[out] = m.face_labels[f];
    ++out;
  }
  m.faces.resize(out);
  if (!m.face_labels.empty()) m.face_labels.resize(out);
  // Unreferenced vertices are left in place: indices stay valid and the distance ignores them.
  return dropped;
}

ImageGeometry model_grid(const SurfaceMesh& m, double spacing, double margin, const std::string& where) {
  Eigen::Vector3d lo = m.vertices[0], hi = lo;
  for (const auto& v : m.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  ImageGeometry G;
  G.spacing_mm = Eigen::Vector3d::Constant(spacing);
  G.origin_mm = lo - Eigen::Vector3d::Constant(margin);
  double n[3];
  for (int a = 0; a < 3; ++a) n[a] = std::ceil((hi[a] - lo[a] + 2.0 * margin) / spacing) + 1.0;
  if (!(n[0] * n[1] * n[2] <= static_cast<double>(default_limits().max_voxels)) || n[0] > 65535 || n[1] > 65535 ||
      n[2] > 65535)
    fail(where, "grid-spacing",
         "the grid would have " + number(n[0]) + " x " + number(n[1]) + " x " + number(n[2]) + " points, above the limit of " +
             std::to_string(default_limits().max_voxels) +
             (default_limits().max_voxels_origin.empty() ? "" : " (" + default_limits().max_voxels_origin + ")"));
  for (int a = 0; a < 3; ++a) G.size[static_cast<std::size_t>(a)] = static_cast<std::int64_t>(n[a]);
  return G;
}

}  // namespace

SurfaceModelResult surface_model_distance(SurfaceMesh m, const SurfaceModelParams& params, const ProgressFn& progress) {
  const std::string& where = params.where;
  SurfaceModelResult result;
  SurfaceModelReport& rep = result.report;
  StepClock clock(rep.timings, progress);
  rep.threads = resolve_threads(params.threads);
  const int threads = rep.threads;
  if (!(params.unit_mm > 0.0) || !std::isfinite(params.unit_mm)) fail(where, "input-unit", "must be > 0 mm");
  const double s = params.grid_spacing_mm;
  if (!(s > 0.0) || !std::isfinite(s)) fail(where, "grid-spacing", "must be > 0 mm, got " + number(s));
  const double min_band = 0.5 * std::sqrt(3.0) * s;
  rep.band_mm = params.band_mm ? *params.band_mm : 3.0 * s;
  if (!(rep.band_mm >= min_band) || !std::isfinite(rep.band_mm))
    fail(where, "band", number(rep.band_mm) + " mm is narrower than half a voxel's diagonal (" + number(min_band) + " mm)");

  clock.start("prepare");
  rep.input_vertices = static_cast<std::int64_t>(m.vertices.size());
  rep.input_faces = static_cast<std::int64_t>(m.faces.size());
  for (auto& v : m.vertices) v *= params.unit_mm;
  {
    // Strip triangles with a repeated corner carry no surface.
    std::size_t out = 0;
    for (std::size_t f = 0; f < m.faces.size(); ++f) {
      const auto& t = m.faces[f];
      if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) continue;
      m.faces[out] = t;
      if (!m.face_labels.empty()) m.face_labels[out] = m.face_labels[f];
      if (!m.face_groups.empty()) m.face_groups[out] = m.face_groups[f];
      ++out;
    }
    rep.dropped_faces = static_cast<std::int64_t>(m.faces.size() - out);
    m.faces.resize(out);
    if (!m.face_labels.empty()) m.face_labels.resize(out);
    if (!m.face_groups.empty()) m.face_groups.resize(out);
  }
  if (m.faces.empty()) fail(where, "faces", "the model has no triangle");
  close_model(m, rep);
  m.face_groups.clear();
  rep.pieces_dropped = keep_largest_piece(m);
  if (measure_mesh(m).enclosed_volume_mm3 < 0.0) {
    for (auto& f : m.faces) std::swap(f[1], f[2]);
    for (auto& n : m.vertex_normals) n = -n;
    rep.reoriented = true;
  }
  rep.mesh = measure_mesh(m);
  const ImageGeometry G = model_grid(m, s, rep.band_mm + 2.0 * s, where);
  rep.grid = G;
  clock.stop();

  clock.start("band");
  std::vector<std::uint8_t> cls(static_cast<std::size_t>(G.voxel_count()), 0);
  BandPoints band;
  {
    const MeshDistance to_mesh(m, threads);
    BandOptions bo;
    bo.band_mm = rep.band_mm;
    bo.threads = threads;
    rep.band = correct_narrow_band(to_mesh, m, G, cls, band, bo, progress);
  }
  clock.stop();

  // Sides from the winding number. It jumps only across the surface, where the pseudo-normal
  // sign changes too: so each run of band points along a grid row with one pseudo-normal sign
  // takes the side of the winding number at its point farthest from the wall (the cheapest to
  // evaluate), then each region beyond the band the side at one of its points.
  clock.start("sign");
  const WindingNumber wn(m);
  const auto nb = static_cast<std::int64_t>(band.index.size());
  std::vector<std::int64_t> run_first;  // band positions where a run starts
  for (std::int64_t q = 0; q < nb; ++q) {
    const auto Q = static_cast<std::size_t>(q);
    if (q == 0 || band.index[Q] != band.index[Q - 1] + 1 || band.index[Q] % G.size[0] == 0 ||
        (band.distance_mm[Q] < 0.0f) != (band.distance_mm[Q - 1] < 0.0f))
      run_first.push_back(q);
  }
  run_first.push_back(nb);
  const auto runs = static_cast<std::int64_t>(run_first.size()) - 1;
  std::vector<double> w(static_cast<std::size_t>(runs));
  const Eigen::Matrix3d A = G.world_from_index_linear();
  parallel_for(runs, 256, threads, [&](std::int64_t b, std::int64_t e) {
    for (std::int64_t r = b; r < e; ++r) {
      std::int64_t at = run_first[static_cast<std::size_t>(r)];
      for (std::int64_t q = at; q < run_first[static_cast<std::size_t>(r + 1)]; ++q)
        if (std::abs(band.distance_mm[static_cast<std::size_t>(q)]) > std::abs(band.distance_mm[static_cast<std::size_t>(at)])) at = q;
      const std::int64_t n = band.index[static_cast<std::size_t>(at)];
      const std::int64_t i = n % G.size[0], j = (n / G.size[0]) % G.size[1], k = n / (G.size[0] * G.size[1]);
      w[static_cast<std::size_t>(r)] = wn.at(G.origin_mm + A * Eigen::Vector3d(double(i), double(j), double(k)));
    }
  });
  rep.winding_evaluations = runs;
  rep.band.sign_disagreements = 0;
  rep.band_winding_min = std::numeric_limits<double>::infinity();
  rep.band_winding_max = -rep.band_winding_min;
  for (std::int64_t r = 0; r < runs; ++r) {
    const double wr = w[static_cast<std::size_t>(r)];
    // A run lying on the wall itself (one point, at a vertex or on a face) has no reliable
    // winding number: it keeps the pseudo-normal's side and counts for nothing.
    const auto first = static_cast<std::size_t>(run_first[static_cast<std::size_t>(r)]);
    const bool on_wall = run_first[static_cast<std::size_t>(r) + 1] - run_first[static_cast<std::size_t>(r)] == 1 &&
                         std::abs(band.distance_mm[first]) < 1e-6f;
    if (!on_wall) {
      rep.band_winding_min = std::min(rep.band_winding_min, wr);
      rep.band_winding_max = std::max(rep.band_winding_max, wr);
      if (wr > 0.25 && wr < 0.75) ++rep.ambiguous_runs;
    }
    const bool inside = on_wall ? band.distance_mm[first] < 0.0f : wr > 0.5;
    for (std::int64_t q = run_first[static_cast<std::size_t>(r)]; q < run_first[static_cast<std::size_t>(r + 1)]; ++q) {
      float& d = band.distance_mm[static_cast<std::size_t>(q)];
      if ((d < 0.0f) != inside && d != 0.0f) ++rep.band.sign_disagreements;
      d = inside ? -std::abs(d) : std::abs(d);
      if (inside) cls[static_cast<std::size_t>(band.index[static_cast<std::size_t>(q)])] |= kGridInside;
    }
  }
  if (!(rep.band_winding_max > 0.75))
    fail(where, "winding number",
         "the model encloses no volume (winding number at most " + number(rep.band_winding_max) +
             " near it, 1 inside a closed surface): an open sheet, or a surface too open to tell inside from outside");
  sign_outer_regions(G, cls, wn, rep);
  clock.stop();

  clock.start("distance");
  std::vector<float> distance;
  const DistanceStats ds = propagate_signed_distance(G, cls, band, distance, threads, progress);
  if (ds.unseeded > 0) fail(where, "grid", "the distance transform left points without a finite value");
  rep.grid_min_mm = ds.min_mm;
  rep.grid_max_mm = ds.max_mm;
  clock.stop();

  result.mesh = std::move(m);
  result.grid.geometry = G;
  result.grid.distance_mm = std::move(distance);
  return result;
}

}  // namespace endoproto
