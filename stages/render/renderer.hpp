// Renderer: ray casting of a duct's wall (a SurfaceMesh, LPS mm) as the endoscope's camera sees
// it under its headlight (stages/render/headlight.hpp). The acceleration structure is built once
// per mesh; each frame is cast in 16 x 16 pixel tiles shared out over a persistent set of
// threads, in ray packets. Images are deterministic: the same bytes whatever the thread count.
// The ray-casting library is private to renderer.cpp; this header needs only Eigen.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "formats/mesh.hpp"
#include "stages/render/camera.hpp"
#include "stages/render/headlight.hpp"

namespace endoproto::render {

// Row-major, top row first, 3 bytes per pixel in the order R, G, B.
struct RgbImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
};

// Distance (mm) from the camera to the first hit along each pixel's ray, +infinity where the
// ray leaves the mesh. Row-major like RgbImage.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> distance_mm;
};

struct RenderStats {
  long long rays = 0;
  long long hits = 0;  // rays that met the wall; from inside a closed mesh, every ray
};

struct RendererOptions {
  int threads = 0;  // <= 0: one per hardware core
  // How many rays go into one packet: 16, 8, 4 (SIMD packets) or 1 (single rays, a tile at a time).
  int packet_size = 16;
  // Vertices that move between frames (set_vertices): a two-level structure whose mesh is refitted
  // (Embree's refit build quality) rather than rebuilt. A still mesh keeps the high-quality tree.
  bool deformable = false;
};

struct RayHit {
  bool hit = false;
  double distance_mm = 0.0;                         // along the unit direction
  Eigen::Vector3d normal = Eigen::Vector3d::Zero(); // unit face normal, LPS, from the winding
                                                    // (outward for a mesh wound as formats/mesh.hpp says)
  int face = -1;
};

class Renderer {
 public:
  // Builds the acceleration structure. Coordinates are shifted to the mesh's bounding-box centre
  // before they are rounded to single precision, so distances keep about 1e-5 mm of precision
  // for a mesh of a few hundred mm. Throws FormatError(where, field, ...) for a mesh without
  // triangles or one that fails validate_mesh, and for invalid options.
  explicit Renderer(const SurfaceMesh& mesh, const RendererOptions& options = {},
                    std::string_view where = "mesh");
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Moves the mesh's vertices (as many as it has, LPS mm; the triangles stay) and refits the
  // ray-casting structure over them; needs options.deformable. Returns the refit's time, s.
  // Throws FormatError on a wrong count, a non-finite vertex or a still renderer.
  double set_vertices(const std::vector<Eigen::Vector3d>& vertices_mm);

  int threads() const;
  std::size_t triangle_count() const;
  std::size_t vertex_count() const;

  // Renders one frame into `image` (and `depth` if given), resizing them as needed and reusing
  // their storage. One frame at a time: a Renderer is not to be shared between threads.
  // Throws FormatError naming the camera, light or size at fault.
  RenderStats render(const Camera& camera, int width, int height, const Headlight& light,
                     RgbImage& image, DepthImage* depth = nullptr);
  RgbImage render(const Camera& camera, int width, int height, const Headlight& light = {});

  // The plain baseline the benchmark compares with: one rtcIntersect1 call per pixel, row after
  // row on the calling thread, the same shading. Same image as render() up to ties at edges.
  RenderStats render_single_rays(const Camera& camera, int width, int height,
                                 const Headlight& light, RgbImage& image);

  // The first hit along origin + t * direction, t > 0 (direction of any non-zero length).
  RayHit intersect(const Eigen::Vector3d& origin_mm, const Eigen::Vector3d& direction) const;

  // Whether a point lies inside the mesh: the parity of wall crossings along three fixed
  // directions, by majority. Meaningful for a closed mesh; for a mesh with open ends a point
  // whose rays leave through an opening counts as outside.
  bool contains(const Eigen::Vector3d& point_mm) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace endoproto::render
