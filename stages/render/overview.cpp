#include "stages/render/overview.hpp"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

#include "formats/error.hpp"
#include "stages/render/camera.hpp"
#include "stages/render/embree_ray.hpp"
#include "stages/render/tile_pool.hpp"

namespace endoproto::render {

namespace {

constexpr int kTile = 16;

struct Axes {
  Eigen::Vector3d forward, up;
};

Axes side_axes(ViewSide side) {
  using V = Eigen::Vector3d;
  switch (side) {
    case ViewSide::Anterior: return {V::UnitY(), V::UnitZ()};
    case ViewSide::Posterior: return {-V::UnitY(), V::UnitZ()};
    case ViewSide::Left: return {-V::UnitX(), V::UnitZ()};
    case ViewSide::Right: return {V::UnitX(), V::UnitZ()};
    case ViewSide::Superior: return {-V::UnitZ(), -V::UnitY()};
    case ViewSide::Inferior: return {V::UnitZ(), -V::UnitY()};
  }
  return {V::UnitY(), V::UnitZ()};
}

bool unit_range(double v) { return std::isfinite(v) && v >= 0.0 && v <= 1.0; }

// Owns an Embree device and scene; released whatever happens.
struct Scene {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  ~Scene() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

}  // namespace

std::optional<ViewSide> parse_view_side(std::string_view name) {
  if (name == "anterior") return ViewSide::Anterior;
  if (name == "posterior") return ViewSide::Posterior;
  if (name == "left") return ViewSide::Left;
  if (name == "right") return ViewSide::Right;
  if (name == "superior") return ViewSide::Superior;
  if (name == "inferior") return ViewSide::Inferior;
  return std::nullopt;
}

ViewSide widest_view_side(const Eigen::AlignedBox3d& box) {
  const Eigen::Vector3d size = box.sizes();
  if (size.y() <= size.x() && size.y() <= size.z()) return ViewSide::Anterior;
  if (size.x() <= size.z()) return ViewSide::Left;
  return ViewSide::Superior;
}

Eigen::Vector2d OrthoView::project(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d d = p - centre_mm;
  return {0.5 * width + d.dot(right) / mm_per_pixel, 0.5 * height + d.dot(down) / mm_per_pixel};
}

OrthoView fit_ortho_view(const Eigen::AlignedBox3d& box, ViewSide side, int width, int height, double margin) {
  validate_image_size(width, height, "overview");
  if (box.isEmpty() || !box.min().allFinite() || !box.max().allFinite())
    fail("overview", "bounds", "nothing to show: the scene's bounding box is empty");
  if (!(margin >= 0.0 && margin < 0.5)) fail("overview", "margin", "must be in [0, 0.5)");
  const Axes a = side_axes(side);
  OrthoView v;
  v.forward = a.forward;
  v.down = -a.up;
  v.right = a.forward.cross(a.up);
  v.centre_mm = box.center();
  v.width = width;
  v.height = height;
  // The box's extent across the image, measured along right and down (axis-aligned directions).
  const Eigen::Vector3d size = box.sizes();
  const double across = std::abs(v.right.dot(size)), along = std::abs(v.down.dot(size));
  const double pad = margin * std::min(width, height);
  const double usable_w = std::max(1.0, width - 2.0 * pad), usable_h = std::max(1.0, height - 2.0 * pad);
  v.mm_per_pixel = std::max({across / usable_w, along / usable_h, 1e-6});
  return v;
}

void render_overview(const SurfaceMesh& duct, const std::vector<TubeSegment>& tubes, const OrthoView& view,
                     const ColourScale& scale, const OverviewStyle& style, OverviewImage& out, int threads,
                     std::string_view where) {
  const std::string w(where);
  if (!duct.faces.empty()) validate_mesh(duct, w + ": mesh");
  validate_colour_scale(scale, w + ": colour scale");
  validate_image_size(view.width, view.height, w);
  if (!(view.mm_per_pixel > 0.0) || !std::isfinite(view.mm_per_pixel) || !view.centre_mm.allFinite())
    fail(w, "view", "needs a finite centre and a scale > 0");
  if (!unit_range(style.opacity_facing) || !unit_range(style.opacity_grazing) || !unit_range(style.ambient))
    fail(w, "style", "opacities and ambient must be in [0, 1]");
  if (style.max_wall_layers < 1) fail(w, "style", "max_wall_layers must be >= 1");
  for (std::size_t i = 0; i < tubes.size(); ++i) {
    const TubeSegment& t = tubes[i];
    if (!t.a_mm.allFinite() || !t.b_mm.allFinite() || !(t.radius_a_mm > 0.0) || !(t.radius_b_mm > 0.0) ||
        !std::isfinite(t.radius_a_mm) || !std::isfinite(t.radius_b_mm) || !std::isfinite(t.value_a) ||
        !std::isfinite(t.value_b) || t.object < 0)
      fail(w, "tubes[" + std::to_string(i) + "]", "needs finite ends, values and radii > 0, and an object >= 0");
  }

  // Coordinates relative to the view's centre, so single precision keeps its digits.
  const Eigen::Vector3d c = view.centre_mm;
  double reach = 1.0;  // how far the scene extends from the centre, mm
  std::vector<float> vertices(3 * duct.vertices.size() + 1, 0.0f);
  for (std::size_t i = 0; i < duct.vertices.size(); ++i) {
    const Eigen::Vector3d p = duct.vertices[i] - c;
    reach = std::max(reach, p.norm());
    for (int k = 0; k < 3; ++k) vertices[3 * i + static_cast<std::size_t>(k)] = static_cast<float>(p[k]);
  }
  std::vector<unsigned> indices(3 * duct.faces.size());
  for (std::size_t f = 0; f < duct.faces.size(); ++f)
    for (std::size_t k = 0; k < 3; ++k) indices[3 * f + k] = static_cast<unsigned>(duct.faces[f][k]);
  // Round linear curves: (x, y, z, radius) per vertex, two vertices of its own per segment.
  std::vector<float> curve_vertices(8 * tubes.size());
  std::vector<unsigned> curve_index(tubes.size());
  for (std::size_t i = 0; i < tubes.size(); ++i) {
    const TubeSegment& t = tubes[i];
    const Eigen::Vector3d a = t.a_mm - c, b = t.b_mm - c;
    reach = std::max({reach, a.norm() + t.radius_a_mm, b.norm() + t.radius_b_mm});
    float* v = curve_vertices.data() + 8 * i;
    for (int k = 0; k < 3; ++k) {
      v[k] = static_cast<float>(a[k]);
      v[4 + k] = static_cast<float>(b[k]);
    }
    v[3] = static_cast<float>(t.radius_a_mm);
    v[7] = static_cast<float>(t.radius_b_mm);
    curve_index[i] = static_cast<unsigned>(2 * i);
  }

  TilePool pool(threads);
  Scene s;
  const std::string config = "threads=" + std::to_string(pool.size());
  s.device = rtcNewDevice(config.c_str());
  if (!s.device) throw std::runtime_error("ray casting: cannot create an Embree device");
  s.scene = rtcNewScene(s.device);
  unsigned tube_id = RTC_INVALID_GEOMETRY_ID;
  if (!duct.faces.empty()) {
    RTCGeometry g = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices.data(), 0,
                               3 * sizeof(float), duct.vertices.size());
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, indices.data(), 0,
                               3 * sizeof(unsigned), duct.faces.size());
    rtcCommitGeometry(g);
    rtcAttachGeometry(s.scene, g);
    rtcReleaseGeometry(g);
  }
  if (!tubes.empty()) {
    RTCGeometry g = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, curve_vertices.data(), 0,
                               4 * sizeof(float), 2 * tubes.size());
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, curve_index.data(), 0,
                               sizeof(unsigned), tubes.size());
    rtcCommitGeometry(g);
    tube_id = rtcAttachGeometry(s.scene, g);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(s.scene);
  if (const RTCError err = rtcGetDeviceError(s.device); err != RTC_ERROR_NONE)
    throw std::runtime_error("ray casting: Embree scene build failed (error " + std::to_string(err) + ")");

  const int width = view.width, height = view.height;
  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  out.image.width = width;
  out.image.height = height;
  out.image.rgb.resize(3 * pixels);
  out.object.assign(pixels, -1);
  out.value.assign(pixels, std::numeric_limits<float>::quiet_NaN());

  // Rays start outside everything and run along forward; a wall layer is passed by moving tnear
  // just beyond it (far above float rounding at the scene's scale, far below any wall spacing).
  const float start = static_cast<float>(reach + 1.0);
  const float step_past = static_cast<float>(1e-6 * (reach + 1.0) + 1e-4);
  const Eigen::Vector3f fwd = view.forward.cast<float>();
  const double ambient = style.ambient, diffuse = 1.0 - style.ambient;
  const int tiles_x = (width + kTile - 1) / kTile, tiles_y = (height + kTile - 1) / kTile;

  const std::function<void(std::size_t)> body = [&](std::size_t tile) {
    const unsigned int mxcsr = _mm_getcsr();
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    const int x0 = static_cast<int>(tile % static_cast<std::size_t>(tiles_x)) * kTile;
    const int y0 = static_cast<int>(tile / static_cast<std::size_t>(tiles_x)) * kTile;
    for (int py = y0; py < std::min(y0 + kTile, height); ++py)
      for (int px = x0; px < std::min(x0 + kTile, width); ++px) {
        const Eigen::Vector3f o =
            ((px + 0.5 - 0.5 * width) * view.mm_per_pixel * view.right +
             (py + 0.5 - 0.5 * height) * view.mm_per_pixel * view.down)
                .cast<float>() -
            start * fwd;
        double acc[3] = {0.0, 0.0, 0.0}, transmit = 1.0;
        const std::size_t at = static_cast<std::size_t>(py) * static_cast<std::size_t>(width) +
                               static_cast<std::size_t>(px);
        float tnear = 0.0f;
        std::array<std::uint8_t, 3> end_colour = style.background_rgb;
        double end_shade = 1.0;
        for (int layer = 0;; ++layer) {
          if (layer == style.max_wall_layers) break;
          RTCRayHit rh;
          start_ray(rh, o.x(), o.y(), o.z(), fwd.x(), fwd.y(), fwd.z(), tnear);
          rtcIntersect1(s.scene, &context, &rh);
          if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) break;
          const Eigen::Vector3f n(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
          const float nn = n.norm();
          const double cos_abs = nn > 0.0f ? std::min(1.0, std::abs(static_cast<double>(n.dot(fwd) / nn))) : 0.0;
          const double shade = ambient + diffuse * cos_abs;
          if (rh.hit.geomID == tube_id) {
            const TubeSegment& t = tubes[rh.hit.primID];
            const double u = std::clamp(static_cast<double>(rh.hit.u), 0.0, 1.0);
            const double value = t.value_a + u * (t.value_b - t.value_a);
            out.object[at] = t.object;
            out.value[at] = static_cast<float>(value);
            end_colour = scale_colour(scale, value);
            end_shade = shade;
            break;
          }
          const double q = 1.0 - cos_abs;
          const double alpha = style.opacity_facing + (style.opacity_grazing - style.opacity_facing) * q * q;
          for (std::size_t k = 0; k < 3; ++k) acc[k] += transmit * alpha * shade * style.wall_rgb[k];
          transmit *= 1.0 - alpha;
          tnear = rh.ray.tfar + step_past;
        }
        std::uint8_t* px_out = out.image.rgb.data() + 3 * at;
        for (std::size_t k = 0; k < 3; ++k) {
          const double v = acc[k] + transmit * end_shade * end_colour[k];
          px_out[k] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
        }
      }
    _mm_setcsr(mxcsr);
  };
  pool.run(static_cast<std::size_t>(tiles_x) * static_cast<std::size_t>(tiles_y), body);
}

}  // namespace endoproto::render
