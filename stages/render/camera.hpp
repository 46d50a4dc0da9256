// The endoscope's camera: a pinhole at the head, looking along the head's axis.
// Frame: LPS, mm, like every point inside endoproto.
//
// Image convention: pixel (0, 0) is the top-left corner; x grows to the right (along
// forward x up), y grows downwards (against up). The pixel (px, py) sees along the ray through
// its centre, (px + 0.5, py + 0.5). Pixels are square; fov_deg is the horizontal field of view.
#pragma once

#include <Eigen/Core>
#include <string_view>

namespace endoproto::render {

struct Camera {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // LPS mm
  Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();     // unit, LPS
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();          // unit, orthogonal to forward
  double fov_deg = 90.0;                                  // horizontal, in (0, 179]
};

// A camera at `position_mm` looking along `forward` (any length > 0), its up the part of
// `up_hint` orthogonal to forward. Throws FormatError(where, field, ...) when forward is zero or
// non-finite, up_hint is (nearly) parallel to forward, or the field of view is out of range.
Camera make_camera(const Eigen::Vector3d& position_mm, const Eigen::Vector3d& forward,
                   const Eigen::Vector3d& up_hint, double fov_deg, std::string_view where = "camera");

// Throws FormatError(where, field, ...) unless the position is finite, forward and up are unit
// (within 1e-6) and orthogonal (|forward . up| < 1e-6), and fov_deg is in (0, 179].
void validate_camera(const Camera& camera, std::string_view where = "camera");

// Largest accepted image side and pixel count: bounds the buffers a caller can make us allocate.
inline constexpr int kMaxImageSide = 16384;
inline constexpr long long kMaxImagePixels = 1LL << 26;

// Throws FormatError(where, "size", ...) unless 1 <= width, height <= kMaxImageSide and
// width * height <= kMaxImagePixels.
void validate_image_size(int width, int height, std::string_view where = "image");

// The view-plane vectors of a camera for a width x height image: the ray of pixel (px, py) runs
// along corner + (px + 0.5) * step_x + (py + 0.5) * step_y (not unit length).
struct ViewPlane {
  Eigen::Vector3d corner;  // forward + top-left corner offset of the image plane at distance 1
  Eigen::Vector3d step_x;  // one pixel to the right
  Eigen::Vector3d step_y;  // one pixel down
};
ViewPlane view_plane(const Camera& camera, int width, int height);

// Unit direction (LPS) of the ray through the centre of pixel (px, py).
Eigen::Vector3d pixel_ray(const Camera& camera, int width, int height, int px, int py);

}  // namespace endoproto::render
