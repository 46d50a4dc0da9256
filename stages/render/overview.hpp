// The overview picture: the duct seen from outside, its wall semi-transparent, with opaque tubes
// inside it (the centreline drawn as tubes coloured by its radius, or the chain's links drawn as
// cylinders coloured by their contact force). Ray-cast (Embree) in an orthographic view, so that
// lengths read the same everywhere in the picture. Frame: LPS, mm.
//
// Shading. Every ray composites, front to back, each wall layer it crosses before the first tube
// (or the background when it meets none). A wall layer seen at |cos| = c between the ray and its
// normal has the opacity
//   alpha(c) = opacity_facing + (opacity_grazing - opacity_facing) (1 - c)^2
// (a glass-like look: faint where the wall faces the viewer, darker at its outline) and the
// colour wall_rgb (ambient + (1 - ambient) c). A tube's colour is scale_colour(value) (ambient +
// (1 - ambient) c), which is exactly the scale's colour where the tube faces the viewer (c = 1,
// its axis line). The light comes from the viewer. Images are the same bytes whatever the thread
// count.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "formats/mesh.hpp"
#include "stages/render/colour_scale.hpp"
#include "stages/render/renderer.hpp"

namespace endoproto::render {

// Where the viewer stands, as a radiologist names it (LPS: +x left, +y posterior, +z superior).
// The image's up is superior for the four side views, anterior for the two axial views; its right
// is forward x up, so that from the front (anterior) the patient's left is on the image's right.
enum class ViewSide { Anterior, Posterior, Left, Right, Superior, Inferior };

// "anterior", "posterior", "left", "right", "superior", "inferior"; nullopt for anything else.
std::optional<ViewSide> parse_view_side(std::string_view name);

// The side that shows the box at its largest: the box's thinnest extent runs along the line of
// sight. Anterior for y (the smallest on a tie, then x, then z), left for x, superior for z.
ViewSide widest_view_side(const Eigen::AlignedBox3d& box_mm);

// Orthographic view of a width x height image: the pixel (px, py) sees along `forward` through
// centre_mm + (px + 0.5 - width / 2) mm_per_pixel right + (py + 0.5 - height / 2) mm_per_pixel down.
struct OrthoView {
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d forward = Eigen::Vector3d::UnitY();  // unit: from the viewer into the scene
  Eigen::Vector3d right = Eigen::Vector3d::UnitX();    // unit
  Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();    // unit
  double mm_per_pixel = 1.0;
  int width = 0, height = 0;

  // Continuous image coordinates of a point: (px + 0.5, py + 0.5) is the centre of pixel (px, py).
  Eigen::Vector2d project(const Eigen::Vector3d& point_mm) const;
};

// The view from `side` that shows the whole box, centred, with `margin` (a fraction of the image's
// smaller side) left blank around it. Throws FormatError on an empty or non-finite box or an
// invalid size.
OrthoView fit_ortho_view(const Eigen::AlignedBox3d& box_mm, ViewSide side, int width, int height,
                         double margin = 0.05);

// A straight piece of tube from a to b, its radius and a scalar (for the colour) varying linearly
// between the two ends, with rounded ends (Embree's round linear curve: a cone with spheres at its
// ends, so consecutive pieces join smoothly).
struct TubeSegment {
  Eigen::Vector3d a_mm = Eigen::Vector3d::Zero(), b_mm = Eigen::Vector3d::Zero();
  double radius_a_mm = 0.0, radius_b_mm = 0.0;  // > 0
  double value_a = 0.0, value_b = 0.0;          // the scalar at each end
  int object = 0;                               // >= 0: what it stands for (a branch, a link)
};

struct OverviewStyle {
  double opacity_facing = 0.12;   // in [0, 1]; 0 and 0 cut the wall away entirely
  double opacity_grazing = 0.6;   // in [0, 1]
  std::array<std::uint8_t, 3> wall_rgb{205, 170, 160};
  std::array<std::uint8_t, 3> background_rgb{255, 255, 255};
  double ambient = 0.35;          // in [0, 1]
  int max_wall_layers = 32;       // >= 1: layers composited before a ray gives up (then background)
};

struct OverviewImage {
  RgbImage image;
  // Per pixel, row-major: the `object` of the first tube the ray meets (through the wall), or -1;
  // and the scalar there (interpolated along the segment), or NaN.
  std::vector<int> object;
  std::vector<float> value;
};

// Renders the picture. `duct` may have no faces (tubes only); every tube needs finite ends and
// radii > 0. Throws FormatError(where, field, ...) on an invalid mesh, tube, style, scale or view.
// threads <= 0: one per core.
void render_overview(const SurfaceMesh& duct, const std::vector<TubeSegment>& tubes, const OrthoView& view,
                     const ColourScale& scale, const OverviewStyle& style, OverviewImage& out,
                     int threads = 0, std::string_view where = "overview");

}  // namespace endoproto::render
