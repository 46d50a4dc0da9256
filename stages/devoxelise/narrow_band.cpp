#include "stages/devoxelise/narrow_band.hpp"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "stages/devoxelise/signed_distance.hpp"

namespace endoproto {

namespace {

// Closest-point regions of a triangle (a, b, c).
enum Region { kFace, kVertexA, kVertexB, kVertexC, kEdgeAB, kEdgeBC, kEdgeCA };

// Ericson, Real-Time Collision Detection (2005), 5.1.5, with the Voronoi region reported.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c, Region& region) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    region = kVertexA;
    return a;
  }
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) {
    region = kVertexB;
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    region = kEdgeAB;
    return a + (d1 / (d1 - d3)) * ab;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) {
    region = kVertexC;
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    region = kEdgeCA;
    return a + (d2 / (d2 - d6)) * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    region = kEdgeBC;
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  region = kFace;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

}  // namespace

struct MeshDistance::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> V;                  // relative to centre
  std::vector<std::array<std::int32_t, 3>> F;
  std::vector<Eigen::Vector3d> face_normal;        // unit
  std::vector<Eigen::Vector3d> vertex_normal;      // angle-weighted sum of face normals
  std::vector<std::array<std::int32_t, 3>> across; // face across edge (0-1, 1-2, 2-0), or -1
  std::vector<float> vbuf;
  std::vector<unsigned> ibuf;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

namespace {

struct QueryState {
  const MeshDistance::Impl* m;
  Eigen::Vector3d p;  // relative to centre
  double best_d2;
  std::int32_t face = -1;
  Region region = kFace;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

// Radius that a float BVH bound test cannot wrongly reject: vertices and query point were
// rounded to float, by far less than 1e-4 mm at scan coordinates.
float query_radius(double r) {
  if (!std::isfinite(r)) return std::numeric_limits<float>::infinity();
  return static_cast<float>(r * (1.0 + 1e-6) + 1e-4);
}

bool point_query_callback(RTCPointQueryFunctionArguments* args) {
  auto* st = static_cast<QueryState*>(args->userPtr);
  const auto& t = st->m->F[args->primID];
  Region region;
  const Eigen::Vector3d q = closest_on_triangle(st->p, st->m->V[static_cast<size_t>(t[0])],
                                                st->m->V[static_cast<size_t>(t[1])],
                                                st->m->V[static_cast<size_t>(t[2])], region);
  const double d2 = (q - st->p).squaredNorm();
  if (d2 >= st->best_d2) return false;
  st->best_d2 = d2;
  st->face = static_cast<std::int32_t>(args->primID);
  st->region = region;
  st->point = q;
  args->query->radius = query_radius(std::sqrt(d2));
  return true;
}

}  // namespace

MeshDistance::MeshDistance(const SurfaceMesh& mesh, int threads) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  const size_t nv = mesh.vertices.size(), nf = mesh.faces.size();
  if (nf == 0) throw std::invalid_argument("MeshDistance: empty mesh");
  Eigen::Vector3d lo = mesh.vertices[0], hi = mesh.vertices[0];
  for (const auto& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  m.centre = 0.5 * (lo + hi);
  m.V.resize(nv);
  for (size_t v = 0; v < nv; ++v) m.V[v] = mesh.vertices[v] - m.centre;
  m.F = mesh.faces;

  m.face_normal.resize(nf);
  m.vertex_normal.assign(nv, Eigen::Vector3d::Zero());
  for (size_t f = 0; f < nf; ++f) {
    const auto& t = m.F[f];
    const Eigen::Vector3d& a = m.V[static_cast<size_t>(t[0])];
    const Eigen::Vector3d& b = m.V[static_cast<size_t>(t[1])];
    const Eigen::Vector3d& c = m.V[static_cast<size_t>(t[2])];
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    n = len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
    m.face_normal[f] = n;
    const Eigen::Vector3d* P[3] = {&a, &b, &c};
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e1 = *P[(k + 1) % 3] - *P[k], e2 = *P[(k + 2) % 3] - *P[k];
      const double den = e1.norm() * e2.norm();
      const double angle = den > 0.0 ? std::acos(std::clamp(e1.dot(e2) / den, -1.0, 1.0)) : 0.0;
      m.vertex_normal[static_cast<size_t>(t[k])] += angle * n;
    }
  }
  // Face across every edge, from the sorted undirected edges.
  struct E {
    std::int32_t a, b, face, local;
    bool operator<(const E& o) const { return a != o.a ? a < o.a : b < o.b; }
  };
  std::vector<E> edges;
  edges.reserve(nf * 3);
  for (size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const std::int32_t a = m.F[f][static_cast<size_t>(k)], b = m.F[f][static_cast<size_t>((k + 1) % 3)];
      edges.push_back({std::min(a, b), std::max(a, b), static_cast<std::int32_t>(f), k});
    }
  std::sort(edges.begin(), edges.end());
  m.across.assign(nf, {-1, -1, -1});
  for (size_t s = 0; s + 1 < edges.size(); ++s)
    if (edges[s].a == edges[s + 1].a && edges[s].b == edges[s + 1].b) {
      m.across[static_cast<size_t>(edges[s].face)][static_cast<size_t>(edges[s].local)] = edges[s + 1].face;
      m.across[static_cast<size_t>(edges[s + 1].face)][static_cast<size_t>(edges[s + 1].local)] = edges[s].face;
    }

  const std::string config = "threads=" + std::to_string(resolve_threads(threads));
  m.device = rtcNewDevice(config.c_str());
  if (!m.device) throw std::runtime_error("Embree: cannot create a device");
  m.scene = rtcNewScene(m.device);
  rtcSetSceneBuildQuality(m.scene, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Embree reads vertices with 16-byte loads: one float of padding after the last.
  m.vbuf.resize(3 * nv + 1, 0.0f);
  for (size_t v = 0; v < nv; ++v)
    for (int k = 0; k < 3; ++k) m.vbuf[3 * v + static_cast<size_t>(k)] = static_cast<float>(m.V[v][k]);
  m.ibuf.resize(3 * nf);
  for (size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) m.ibuf[3 * f + static_cast<size_t>(k)] = static_cast<unsigned>(m.F[f][static_cast<size_t>(k)]);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, m.vbuf.data(), 0,
                             3 * sizeof(float), nv);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, m.ibuf.data(), 0,
                             3 * sizeof(unsigned), nf);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(m.scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(m.scene);
  const RTCError err = rtcGetDeviceError(m.device);
  if (err != RTC_ERROR_NONE) throw std::runtime_error("Embree: scene build failed (error " + std::to_string(err) + ")");
}

MeshDistance::~MeshDistance() = default;

MeshDistance::Closest MeshDistance::closest(const Eigen::Vector3d& p, double radius_mm) const {
  const Impl& m = *impl_;
  QueryState st{&m, p - m.centre, std::isfinite(radius_mm) ? radius_mm * radius_mm : std::numeric_limits<double>::infinity()};
  RTCPointQuery q;
  q.x = static_cast<float>(st.p.x());
  q.y = static_cast<float>(st.p.y());
  q.z = static_cast<float>(st.p.z());
  q.time = 0.0f;
  q.radius = query_radius(radius_mm);
  RTCPointQueryContext context;
  rtcInitPointQueryContext(&context);
  rtcPointQuery(m.scene, &q, &context, point_query_callback, &st);

  Closest out;
  if (st.face < 0) return out;
  out.found = true;
  out.distance_mm = std::sqrt(st.best_d2);
  out.point = st.point + m.centre;
  out.face = st.face;
  const auto& t = m.F[static_cast<size_t>(st.face)];
  Eigen::Vector3d n;
  const std::int32_t fa = st.face;
  auto edge_normal = [&](int local) {
    const std::int32_t g = m.across[static_cast<size_t>(fa)][static_cast<size_t>(local)];
    return g >= 0 ? Eigen::Vector3d(m.face_normal[static_cast<size_t>(fa)] + m.face_normal[static_cast<size_t>(g)])
                  : m.face_normal[static_cast<size_t>(fa)];
  };
  switch (st.region) {
    case kFace: n = m.face_normal[static_cast<size_t>(fa)]; break;
    case kVertexA: n = m.vertex_normal[static_cast<size_t>(t[0])]; break;
    case kVertexB: n = m.vertex_normal[static_cast<size_t>(t[1])]; break;
    case kVertexC: n = m.vertex_normal[static_cast<size_t>(t[2])]; break;
    case kEdgeAB: n = edge_normal(0); break;
    case kEdgeBC: n = edge_normal(1); break;
    default: n = edge_normal(2); break;
  }
  const double s = (st.p - st.point).dot(n);
  out.sign = out.distance_mm == 0.0 ? 0 : (s < 0.0 ? -1 : 1);
  return out;
}

namespace {

constexpr std::uint8_t kCandidate = 4;

// Sets kCandidate on every point within `radius` points of a marked one along `axis`, for the
// lines through the box lo..hi (inclusive; all marks lie inside it, and it already spans the
// dilated range along `axis`).
void dilate_axis(std::vector<std::uint8_t>& cls, const std::array<std::int64_t, 3>& size, int axis,
                 std::int64_t radius, const std::int64_t lo[3], const std::int64_t hi[3], int threads) {
  const int u = (axis + 1) % 3, v = (axis + 2) % 3;
  const std::int64_t stride[3] = {1, size[0], size[0] * size[1]};
  const std::int64_t nu = hi[u] - lo[u] + 1, nv = hi[v] - lo[v] + 1, n = hi[axis] - lo[axis] + 1;
  if (nu <= 0 || nv <= 0 || n <= 0) return;
  parallel_for(nu * nv, 256, threads, [&](std::int64_t b, std::int64_t e) {
    std::vector<std::uint8_t> marked(static_cast<size_t>(n));
    for (std::int64_t line = b; line < e; ++line) {
      const std::int64_t base = (lo[u] + line % nu) * stride[u] + (lo[v] + line / nu) * stride[v] + lo[axis] * stride[axis];
      const std::int64_t st = stride[axis];
      bool any = false;
      for (std::int64_t p = 0; p < n; ++p) {
        const bool m = (cls[static_cast<size_t>(base + p * st)] & kCandidate) != 0;
        marked[static_cast<size_t>(p)] = m;
        any = any || m;
      }
      if (!any) continue;
      // Sliding window count of marked points in [p - radius, p + radius].
      std::int64_t count = 0;
      for (std::int64_t p = 0; p < std::min(n, radius); ++p) count += marked[static_cast<size_t>(p)];
      for (std::int64_t p = 0; p < n; ++p) {
        if (p + radius < n) count += marked[static_cast<size_t>(p + radius)];
        if (p - radius - 1 >= 0) count -= marked[static_cast<size_t>(p - radius - 1)];
        if (count > 0) cls[static_cast<size_t>(base + p * st)] |= kCandidate;
      }
    }
  });
}

}  // namespace

BandStats correct_narrow_band(const MeshDistance& to_mesh, const SurfaceMesh& mesh, const ImageGeometry& grid,
                              std::vector<std::uint8_t>& cls, BandPoints& band,
                              const BandOptions& options, const ProgressFn& progress) {
  const int threads = resolve_threads(options.threads);
  const auto& N = grid.size;
  const std::int64_t count = grid.voxel_count();
  if (static_cast<std::int64_t>(cls.size()) != count)
    throw std::invalid_argument("correct_narrow_band: classes do not match the grid");

  double longest = 0.0;
  for (const auto& t : mesh.faces)
    for (int k = 0; k < 3; ++k)
      longest = std::max(longest, (mesh.vertices[static_cast<size_t>(t[static_cast<size_t>(k)])] -
                                   mesh.vertices[static_cast<size_t>(t[static_cast<size_t>((k + 1) % 3)])])
                                      .squaredNorm());
  longest = std::sqrt(longest);

  // Corners of the cells that hold a vertex, then a separable dilation confined to their
  // bounding box widened by the radius (a duct fills little of its scan).
  std::int64_t lo[3] = {N[0], N[1], N[2]}, hi[3] = {-1, -1, -1};
  for (const auto& v : mesh.vertices) {
    const Eigen::Vector3d u = grid.index_from_world(v);
    std::int64_t c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(u[a])), 0,
                                      std::max<std::int64_t>(0, N[static_cast<size_t>(a)] - 2));
    for (int d = 0; d < 8; ++d) {
      const std::int64_t ijk[3] = {std::min(c[0] + (d & 1), N[0] - 1), std::min(c[1] + ((d >> 1) & 1), N[1] - 1),
                                   std::min(c[2] + ((d >> 2) & 1), N[2] - 1)};
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], ijk[a]);
        hi[a] = std::max(hi[a], ijk[a]);
      }
      cls[static_cast<size_t>(grid.linear_index(ijk[0], ijk[1], ijk[2]))] |= kCandidate;
    }
  }
  for (int a = 0; a < 3; ++a) {
    const auto r = std::max<std::int64_t>(
        1, static_cast<std::int64_t>(std::ceil((options.band_mm + longest) / grid.spacing_mm[a])));
    lo[a] = std::max<std::int64_t>(0, lo[a] - r);
    hi[a] = std::min<std::int64_t>(N[static_cast<size_t>(a)] - 1, hi[a] + r);
    dilate_axis(cls, N, a, r, lo, hi, threads);
  }
  if (progress) progress("band", 0.05);

  const std::int64_t slices = N[2];
  std::vector<BandStats> per_slice(static_cast<size_t>(slices));
  std::vector<BandPoints> slice_points(static_cast<size_t>(slices));
  if (mesh.vertices.empty()) return BandStats{};
  const Eigen::Matrix3d A = grid.world_from_index_linear();
  parallel_for(
      slices, 1, threads,
      [&](std::int64_t b, std::int64_t e) {
        for (std::int64_t k = b; k < e; ++k) {
          BandStats st;
          BandPoints& bp = slice_points[static_cast<size_t>(k)];
          if (k < lo[2] || k > hi[2]) continue;
          for (std::int64_t j = lo[1]; j <= hi[1]; ++j) {
            // The closest point of the previous candidate of the row bounds this one's distance:
            // a query radius that tight lets the BVH skip almost every triangle.
            bool have_last = false;
            Eigen::Vector3d last = Eigen::Vector3d::Zero();
            for (std::int64_t i = lo[0]; i <= hi[0]; ++i) {
              const auto n = static_cast<size_t>(grid.linear_index(i, j, k));
              std::uint8_t& c = cls[n];
              if (!(c & kCandidate)) {
                have_last = false;
                continue;
              }
              c = static_cast<std::uint8_t>(c & ~kCandidate);
              ++st.candidates;
              const Eigen::Vector3d p =
                  grid.origin_mm + A * Eigen::Vector3d(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k));
              double radius = options.band_mm;
              if (have_last) radius = std::min(radius, (p - last).norm() * (1.0 + 1e-9) + 1e-9);
              MeshDistance::Closest q = to_mesh.closest(p, radius);
              if (!q.found && radius < options.band_mm) q = to_mesh.closest(p, options.band_mm);
              if (q.found) {
                have_last = true;
                last = q.point;
              } else {
                have_last = false;
              }
              if (!q.found || q.distance_mm > options.band_mm) continue;
              const int mask_sign = (c & kGridInside) ? -1 : 1;
              if (q.distance_mm > std::max(1e-6, options.mask_reliable_beyond_mm) && q.sign != mask_sign)
                ++st.sign_disagreements;
              const int sign = options.sign_from_mask ? mask_sign : (q.sign == 0 ? mask_sign : q.sign);
              c |= kGridExact;
              bp.index.push_back(static_cast<std::int64_t>(n));
              bp.distance_mm.push_back(static_cast<float>(sign * q.distance_mm));
              bp.closest_mm.push_back(q.point.cast<float>());
              ++st.exact_points;
            }
          }
          per_slice[static_cast<size_t>(k)] = st;
        }
      },
      [&](double f) {
        if (progress) progress("band", 0.05 + 0.95 * f);
      });
  BandStats total;
  for (const auto& s : per_slice) {
    total.candidates += s.candidates;
    total.exact_points += s.exact_points;
    total.sign_disagreements += s.sign_disagreements;
  }
  band.index.reserve(band.index.size() + static_cast<size_t>(total.exact_points));
  band.distance_mm.reserve(band.index.capacity());
  band.closest_mm.reserve(band.index.capacity());
  for (auto& s : slice_points) {
    band.index.insert(band.index.end(), s.index.begin(), s.index.end());
    band.distance_mm.insert(band.distance_mm.end(), s.distance_mm.begin(), s.distance_mm.end());
    band.closest_mm.insert(band.closest_mm.end(), s.closest_mm.begin(), s.closest_mm.end());
    s = BandPoints{};
  }
  return total;
}

}  // namespace endoproto
