#include "stages/render/renderer.hpp"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

#include "formats/error.hpp"
#include "stages/render/embree_ray.hpp"
#include "stages/render/tile_pool.hpp"

namespace endoproto::render {

namespace {

constexpr int kTile = 16;
// Linear colour is looked up by its square root: the display curve is steepest near black, and
// the root spreads the table's entries there (one entry is below 0.1 of a level everywhere).
constexpr int kLutSize = 4096;

// The shading constants of one frame, in single precision.
struct Shading {
  float ambient, gain, inv_reference, inv_depth_range;
  bool by_depth;
  std::array<float, 3> albedo, near_albedo, far_albedo;
  std::array<std::uint8_t, kLutSize> lut;
};

void make_shading(const Headlight& l, Shading& s) {
  s.ambient = static_cast<float>(l.ambient);
  s.gain = static_cast<float>(l.gain);
  s.inv_reference = static_cast<float>(1.0 / l.reference_mm);
  s.inv_depth_range = static_cast<float>(1.0 / l.depth_range_mm);
  s.by_depth = l.colouring == Colouring::Depth;
  for (std::size_t c = 0; c < 3; ++c) {
    s.albedo[c] = static_cast<float>(l.albedo[c]);
    s.near_albedo[c] = static_cast<float>(l.near_albedo[c]);
    s.far_albedo[c] = static_cast<float>(l.far_albedo[c]);
  }
  for (int i = 0; i < kLutSize; ++i) {
    const double v = static_cast<double>(i) / (kLutSize - 1);
    s.lut[static_cast<std::size_t>(i)] =
        static_cast<std::uint8_t>(std::lround(255.0 * std::pow(v * v, 1.0 / l.gamma)));
  }
}

// Colour of one hit: t the distance (mm), cos_abs = |cos| between the ray and the wall normal.
inline void shade(const Shading& s, float t, float cos_abs, std::uint8_t* out) {
  const float q = t * s.inv_reference;
  const float e = s.ambient + s.gain * cos_abs / (1.0f + q * q);
  std::array<float, 3> a = s.albedo;
  if (s.by_depth) {
    const float w = std::min(t * s.inv_depth_range, 1.0f);
    for (std::size_t c = 0; c < 3; ++c) a[c] = (1.0f - w) * s.near_albedo[c] + w * s.far_albedo[c];
  }
  for (std::size_t c = 0; c < 3; ++c) {
    const float lin = std::min(a[c] * e, 1.0f);
    out[c] = s.lut[static_cast<std::size_t>(std::sqrt(lin) * (kLutSize - 1) + 0.5f)];
  }
}

// The ray generator of one frame, in single precision, origin relative to the mesh centre.
struct Rays {
  float ox, oy, oz;
  float cx, cy, cz, sxx, sxy, sxz, syx, syy, syz;
  void direction(int px, int py, float& dx, float& dy, float& dz) const {
    const float u = static_cast<float>(px) + 0.5f, v = static_cast<float>(py) + 0.5f;
    dx = cx + u * sxx + v * syx;
    dy = cy + u * sxy + v * syy;
    dz = cz + u * sxz + v * syz;
    const float inv = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
    dx *= inv;
    dy *= inv;
    dz *= inv;
  }
};

// A packet of Embree rays: its type, its intersection call, and its layout on screen, kWide
// columns by K / kWide rows.
template <class T, int Wide, void (*Intersect)(const int*, RTCScene, RTCIntersectContext*, T*)>
struct PacketOf {
  using Type = T;
  static constexpr int kWide = Wide;
  static void intersect(const int* valid, RTCScene s, RTCIntersectContext* c, Type* r) { Intersect(valid, s, c, r); }
};
template <int K>
struct Packet;
template <>
struct Packet<16> : PacketOf<RTCRayHit16, 4, rtcIntersect16> {};
template <>
struct Packet<8> : PacketOf<RTCRayHit8, 4, rtcIntersect8> {};
template <>
struct Packet<4> : PacketOf<RTCRayHit4, 2, rtcIntersect4> {};

struct FrameJob {
  const Rays* rays;
  const Shading* shading;
  int width, height;
  std::uint8_t* rgb;
  float* depth;  // may be null
};

}  // namespace

struct Renderer::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  RTCGeometry geometry = nullptr;  // owned by the scene; kept for set_vertices
  bool deformable = false;
  std::vector<float> vertices;  // xyz per vertex relative to centre, plus one float of padding
  std::vector<unsigned> indices;
  std::vector<Eigen::Vector3d> face_normals;  // unit, LPS, from the winding
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::size_t vertex_count = 0;
  TilePool pool;
  int packet_size = 16;
  Shading shading{};
  Headlight shading_for{};
  bool shading_ready = false;
  std::vector<long long> tile_hits;

  explicit Impl(int threads) : pool(threads) {}
  // The vertices relative to the centre in single precision, and the face normals.
  void load_vertices(const std::vector<Eigen::Vector3d>& v);
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  const Shading& shading_of(const Headlight& l) {
    const bool same = shading_ready && l.ambient == shading_for.ambient && l.gain == shading_for.gain &&
                      l.reference_mm == shading_for.reference_mm && l.gamma == shading_for.gamma &&
                      l.colouring == shading_for.colouring && l.albedo == shading_for.albedo &&
                      l.near_albedo == shading_for.near_albedo && l.far_albedo == shading_for.far_albedo &&
                      l.depth_range_mm == shading_for.depth_range_mm;
    if (!same) {
      make_shading(l, shading);
      shading_for = l;
      shading_ready = true;
    }
    return shading;
  }

  // Cast and shade the pixels [x0, x1) x [y0, y1); returns how many rays hit.
  template <int K>
  long long trace_rect(const FrameJob& job, int x0, int y0, int x1, int y1) const;
  long long trace_rect_single(const FrameJob& job, int x0, int y0, int x1, int y1) const;
};

template <int K>
long long Renderer::Impl::trace_rect(const FrameJob& job, int x0, int y0, int x1, int y1) const {
  using P = Packet<K>;
  constexpr int W = P::kWide, H = K / P::kWide;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) typename P::Type rh;
  alignas(64) int valid[K];
  long long hits = 0;
  const Rays& r = *job.rays;
  for (int by = y0; by < y1; by += H)
    for (int bx = x0; bx < x1; bx += W) {
      for (int k = 0; k < K; ++k) {
        const int px = bx + k % W, py = by + k / W;
        const bool ok = px < x1 && py < y1;
        valid[k] = ok ? -1 : 0;
        float dx = 0, dy = 0, dz = 1;
        if (ok) r.direction(px, py, dx, dy, dz);
        rh.ray.org_x[k] = r.ox;
        rh.ray.org_y[k] = r.oy;
        rh.ray.org_z[k] = r.oz;
        rh.ray.dir_x[k] = dx;
        rh.ray.dir_y[k] = dy;
        rh.ray.dir_z[k] = dz;
        rh.ray.tnear[k] = 0.0f;
        rh.ray.tfar[k] = std::numeric_limits<float>::infinity();
        rh.ray.time[k] = 0.0f;
        rh.ray.mask[k] = 0xFFFFFFFFu;
        rh.ray.id[k] = static_cast<unsigned>(k);
        rh.ray.flags[k] = 0;
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      }
      P::intersect(valid, scene, &context, &rh);
      for (int k = 0; k < K; ++k) {
        if (!valid[k]) continue;
        const int px = bx + k % W, py = by + k / W;
        const std::size_t at = static_cast<std::size_t>(py) * static_cast<std::size_t>(job.width) +
                               static_cast<std::size_t>(px);
        std::uint8_t* out = job.rgb + 3 * at;
        if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
          out[0] = out[1] = out[2] = 0;
          if (job.depth) job.depth[at] = std::numeric_limits<float>::infinity();
          continue;
        }
        ++hits;
        const float nx = rh.hit.Ng_x[k], ny = rh.hit.Ng_y[k], nz = rh.hit.Ng_z[k];
        const float nn = std::sqrt(nx * nx + ny * ny + nz * nz);
        const float dot = nx * rh.ray.dir_x[k] + ny * rh.ray.dir_y[k] + nz * rh.ray.dir_z[k];
        const float cos_abs = nn > 0.0f ? std::min(std::abs(dot) / nn, 1.0f) : 0.0f;
        shade(*job.shading, rh.ray.tfar[k], cos_abs, out);
        if (job.depth) job.depth[at] = rh.ray.tfar[k];
      }
    }
  return hits;
}

long long Renderer::Impl::trace_rect_single(const FrameJob& job, int x0, int y0, int x1, int y1) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  long long hits = 0;
  const Rays& r = *job.rays;
  for (int py = y0; py < y1; ++py)
    for (int px = x0; px < x1; ++px) {
      float dx = 0, dy = 0, dz = 0;
      r.direction(px, py, dx, dy, dz);
      RTCRayHit rh;
      start_ray(rh, r.ox, r.oy, r.oz, dx, dy, dz);
      rtcIntersect1(scene, &context, &rh);
      const std::size_t at = static_cast<std::size_t>(py) * static_cast<std::size_t>(job.width) +
                             static_cast<std::size_t>(px);
      std::uint8_t* out = job.rgb + 3 * at;
      if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
        out[0] = out[1] = out[2] = 0;
        if (job.depth) job.depth[at] = std::numeric_limits<float>::infinity();
        continue;
      }
      ++hits;
      const float nn = std::sqrt(rh.hit.Ng_x * rh.hit.Ng_x + rh.hit.Ng_y * rh.hit.Ng_y + rh.hit.Ng_z * rh.hit.Ng_z);
      const float dot = rh.hit.Ng_x * rh.ray.dir_x + rh.hit.Ng_y * rh.ray.dir_y + rh.hit.Ng_z * rh.ray.dir_z;
      const float cos_abs = nn > 0.0f ? std::min(std::abs(dot) / nn, 1.0f) : 0.0f;
      shade(*job.shading, rh.ray.tfar, cos_abs, out);
      if (job.depth) job.depth[at] = rh.ray.tfar;
    }
  return hits;
}

Renderer::Renderer(const SurfaceMesh& mesh, const RendererOptions& options, std::string_view where) {
  if (mesh.faces.empty()) fail(where, "faces", "the mesh has no triangles: nothing to render");
  validate_mesh(mesh, where);
  if (options.packet_size != 16 && options.packet_size != 8 && options.packet_size != 4 &&
      options.packet_size != 1)
    fail("renderer", "packet_size", "must be 16, 8, 4 or 1 (got " + std::to_string(options.packet_size) + ")");
  impl_ = std::make_unique<Impl>(options.threads);
  Impl& m = *impl_;
  m.packet_size = options.packet_size;

  Eigen::Vector3d lo = mesh.vertices.front(), hi = lo;
  for (const Eigen::Vector3d& v : mesh.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  m.centre = 0.5 * (lo + hi);
  const std::size_t nv = mesh.vertices.size(), nf = mesh.faces.size();
  m.vertex_count = nv;
  m.deformable = options.deformable;
  m.indices.resize(3 * nf);
  for (std::size_t f = 0; f < nf; ++f)
    for (std::size_t k = 0; k < 3; ++k) m.indices[3 * f + k] = static_cast<unsigned>(mesh.faces[f][k]);
  m.load_vertices(mesh.vertices);

  const std::string config = "threads=" + std::to_string(m.pool.size());
  m.device = rtcNewDevice(config.c_str());
  if (!m.device) throw std::runtime_error("ray casting: cannot create an Embree device");
  m.scene = rtcNewScene(m.device);
  // The scene is built once and cast against many millions of times: the better tree pays. A
  // deformable mesh: Embree honours a geometry's refit quality in a low-quality (two-level) scene.
  if (m.deformable) rtcSetSceneFlags(m.scene, RTC_SCENE_FLAG_DYNAMIC);
  rtcSetSceneBuildQuality(m.scene, m.deformable ? RTC_BUILD_QUALITY_LOW : RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geom = rtcNewGeometry(m.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, m.vertices.data(), 0,
                             3 * sizeof(float), nv);
  rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, m.indices.data(), 0,
                             3 * sizeof(unsigned), nf);
  rtcSetGeometryBuildQuality(geom, m.deformable ? RTC_BUILD_QUALITY_REFIT : RTC_BUILD_QUALITY_HIGH);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(m.scene, geom);
  rtcReleaseGeometry(geom);
  m.geometry = geom;
  rtcCommitScene(m.scene);
  const RTCError err = rtcGetDeviceError(m.device);
  if (err != RTC_ERROR_NONE)
    throw std::runtime_error("ray casting: Embree scene build failed (error " + std::to_string(err) + ")");
}

Renderer::~Renderer() = default;

void Renderer::Impl::load_vertices(const std::vector<Eigen::Vector3d>& v) {
  const std::size_t nv = v.size(), nf = indices.size() / 3;
  // Embree reads vertices with 16-byte loads: one float of padding after the last.
  vertices.resize(3 * nv + 1, 0.0f);
  for (std::size_t i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) vertices[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(v[i][k] - centre[k]);
  face_normals.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const Eigen::Vector3d& a = v[indices[3 * f]];
    const Eigen::Vector3d n = (v[indices[3 * f + 1]] - a).cross(v[indices[3 * f + 2]] - a);
    const double len = n.norm();
    face_normals[f] = len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
}

double Renderer::set_vertices(const std::vector<Eigen::Vector3d>& vertices_mm) {
  Impl& m = *impl_;
  if (!m.deformable) fail("renderer", "deformable", "set_vertices needs a renderer made with options.deformable");
  if (vertices_mm.size() != m.vertex_count)
    fail("renderer", "vertices", "expected " + std::to_string(m.vertex_count) + " vertices, got " +
                                     std::to_string(vertices_mm.size()));
  for (std::size_t i = 0; i < vertices_mm.size(); ++i)
    if (!vertices_mm[i].allFinite()) fail("renderer", "vertices[" + std::to_string(i) + "]", "not finite");
  const auto t0 = std::chrono::steady_clock::now();
  m.load_vertices(vertices_mm);
  rtcUpdateGeometryBuffer(m.geometry, RTC_BUFFER_TYPE_VERTEX, 0);
  rtcCommitGeometry(m.geometry);
  rtcCommitScene(m.scene);
  const RTCError err = rtcGetDeviceError(m.device);
  if (err != RTC_ERROR_NONE)
    throw std::runtime_error("ray casting: Embree refit failed (error " + std::to_string(err) + ")");
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int Renderer::threads() const { return impl_->pool.size(); }
std::size_t Renderer::triangle_count() const { return impl_->face_normals.size(); }
std::size_t Renderer::vertex_count() const { return impl_->vertex_count; }

static Rays make_rays(const Camera& camera, int width, int height, const Eigen::Vector3d& centre) {
  const ViewPlane v = view_plane(camera, width, height);
  const Eigen::Vector3d o = camera.position_mm - centre;
  Rays r;
  r.ox = static_cast<float>(o.x());
  r.oy = static_cast<float>(o.y());
  r.oz = static_cast<float>(o.z());
  r.cx = static_cast<float>(v.corner.x());
  r.cy = static_cast<float>(v.corner.y());
  r.cz = static_cast<float>(v.corner.z());
  r.sxx = static_cast<float>(v.step_x.x());
  r.sxy = static_cast<float>(v.step_x.y());
  r.sxz = static_cast<float>(v.step_x.z());
  r.syx = static_cast<float>(v.step_y.x());
  r.syy = static_cast<float>(v.step_y.y());
  r.syz = static_cast<float>(v.step_y.z());
  return r;
}

static void prepare(const Camera& camera, int width, int height, const Headlight& light, RgbImage& image,
                    DepthImage* depth) {
  validate_camera(camera);
  validate_image_size(width, height);
  validate_headlight(light);
  image.width = width;
  image.height = height;
  image.rgb.resize(3 * static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  if (depth) {
    depth->width = width;
    depth->height = height;
    depth->distance_mm.resize(static_cast<std::size_t>(width) * static_cast<std::size_t>(height));
  }
}

RenderStats Renderer::render(const Camera& camera, int width, int height, const Headlight& light,
                             RgbImage& image, DepthImage* depth) {
  prepare(camera, width, height, light, image, depth);
  Impl& m = *impl_;
  const Rays rays = make_rays(camera, width, height, m.centre);
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;
  const std::size_t tiles = static_cast<std::size_t>(tiles_x) * static_cast<std::size_t>(tiles_y);
  m.tile_hits.assign(tiles, 0);
  const FrameJob job{&rays, &m.shading_of(light), width, height, image.rgb.data(),
                     depth ? depth->distance_mm.data() : nullptr};
  const std::function<void(std::size_t)> body = [&](std::size_t t) {
    // Embree's kernels slow down badly on denormals; the caller's mode is restored after the tile.
    const unsigned int mxcsr = _mm_getcsr();
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    const int x0 = static_cast<int>(t % static_cast<std::size_t>(tiles_x)) * kTile;
    const int y0 = static_cast<int>(t / static_cast<std::size_t>(tiles_x)) * kTile;
    const int x1 = std::min(x0 + kTile, width), y1 = std::min(y0 + kTile, height);
    long long hits = 0;
    switch (m.packet_size) {
      case 16: hits = m.trace_rect<16>(job, x0, y0, x1, y1); break;
      case 8: hits = m.trace_rect<8>(job, x0, y0, x1, y1); break;
      case 4: hits = m.trace_rect<4>(job, x0, y0, x1, y1); break;
      default: hits = m.trace_rect_single(job, x0, y0, x1, y1); break;
    }
    m.tile_hits[t] = hits;
    _mm_setcsr(mxcsr);
  };
  m.pool.run(tiles, body);
  RenderStats s;
  s.rays = static_cast<long long>(width) * height;
  for (long long h : m.tile_hits) s.hits += h;
  return s;
}

RgbImage Renderer::render(const Camera& camera, int width, int height, const Headlight& light) {
  RgbImage image;
  render(camera, width, height, light, image, nullptr);
  return image;
}

RenderStats Renderer::render_single_rays(const Camera& camera, int width, int height,
                                         const Headlight& light, RgbImage& image) {
  prepare(camera, width, height, light, image, nullptr);
  Impl& m = *impl_;
  const Rays rays = make_rays(camera, width, height, m.centre);
  const FrameJob job{&rays, &m.shading_of(light), width, height, image.rgb.data(), nullptr};
  RenderStats s;
  s.rays = static_cast<long long>(width) * height;
  s.hits = m.trace_rect_single(job, 0, 0, width, height);
  return s;
}

RayHit Renderer::intersect(const Eigen::Vector3d& origin_mm, const Eigen::Vector3d& direction) const {
  const Impl& m = *impl_;
  RayHit out;
  const double len = direction.norm();
  if (!(len > 0.0) || !std::isfinite(len) || !origin_mm.allFinite()) return out;
  const Eigen::Vector3d d = direction / len, o = origin_mm - m.centre;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  start_ray(rh, static_cast<float>(o.x()), static_cast<float>(o.y()), static_cast<float>(o.z()),
            static_cast<float>(d.x()), static_cast<float>(d.y()), static_cast<float>(d.z()));
  rtcIntersect1(m.scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.hit = true;
  out.distance_mm = rh.ray.tfar;
  out.face = static_cast<int>(rh.hit.primID);
  out.normal = m.face_normals[rh.hit.primID];
  return out;
}

bool Renderer::contains(const Eigen::Vector3d& p) const {
  // Directions far from the axes and from each other, so that a ray rarely grazes an edge of a
  // mesh built on a grid, and one grazing ray is outvoted.
  static const std::array<Eigen::Vector3d, 3> kDirections = {
      Eigen::Vector3d(0.5773, 0.6213, 0.5299).normalized(),
      Eigen::Vector3d(-0.7071, 0.3162, -0.6325).normalized(),
      Eigen::Vector3d(0.2673, -0.8018, 0.5345).normalized()};
  int inside_votes = 0;
  for (const Eigen::Vector3d& d : kDirections) {
    Eigen::Vector3d origin = p;
    int crossings = 0;
    // Bounded: a ray crosses a mesh wall a finite number of times; the bound stops a pathological
    // mesh from looping.
    for (int guard = 0; guard < 100000; ++guard) {
      const RayHit h = intersect(origin, d);
      if (!h.hit) break;
      ++crossings;
      // Restart just past the hit; the step is far above float rounding at the mesh's scale.
      origin = origin + (h.distance_mm + 1e-4) * d;
    }
    if (crossings % 2 == 1) ++inside_votes;
  }
  return inside_votes >= 2;
}

}  // namespace endoproto::render
