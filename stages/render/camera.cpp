#include "stages/render/camera.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "formats/error.hpp"

namespace endoproto::render {

static void check_fov(double fov_deg, std::string_view where) {
  if (!(fov_deg > 0.0 && fov_deg <= 179.0))
    fail(where, "fov_deg", "must be in (0, 179] degrees (got " + std::to_string(fov_deg) + ")");
}

Camera make_camera(const Eigen::Vector3d& position_mm, const Eigen::Vector3d& forward,
                   const Eigen::Vector3d& up_hint, double fov_deg, std::string_view where) {
  if (!position_mm.allFinite()) fail(where, "position_mm", "is not finite");
  const double fn = forward.norm();
  if (!std::isfinite(fn) || fn == 0.0) fail(where, "forward", "is zero or not finite");
  check_fov(fov_deg, where);
  Camera c;
  c.position_mm = position_mm;
  c.forward = forward / fn;
  const Eigen::Vector3d up = up_hint - up_hint.dot(c.forward) * c.forward;
  const double un = up.norm();
  // Below this the up direction is numerically meaningless and the image would spin at random.
  if (!std::isfinite(un) || !(un > 1e-6 * std::max(1.0, up_hint.norm())))
    fail(where, "up", "is zero, not finite or parallel to forward");
  c.up = up / un;
  c.fov_deg = fov_deg;
  return c;
}

void validate_camera(const Camera& c, std::string_view where) {
  if (!c.position_mm.allFinite()) fail(where, "position_mm", "is not finite");
  if (!c.forward.allFinite() || std::abs(c.forward.norm() - 1.0) > 1e-6)
    fail(where, "forward", "must be a finite unit vector");
  if (!c.up.allFinite() || std::abs(c.up.norm() - 1.0) > 1e-6)
    fail(where, "up", "must be a finite unit vector");
  if (std::abs(c.forward.dot(c.up)) > 1e-6) fail(where, "up", "must be orthogonal to forward");
  check_fov(c.fov_deg, where);
}

void validate_image_size(int width, int height, std::string_view where) {
  if (width < 1 || height < 1 || width > kMaxImageSide || height > kMaxImageSide)
    fail(where, "size", "each side must be in [1, " + std::to_string(kMaxImageSide) + "] pixels (got " +
                            std::to_string(width) + "x" + std::to_string(height) + ")");
  if (static_cast<long long>(width) * height > kMaxImagePixels)
    fail(where, "size", "more than " + std::to_string(kMaxImagePixels) + " pixels");
}

ViewPlane view_plane(const Camera& c, int width, int height) {
  const double half_w = std::tan(0.5 * c.fov_deg * std::numbers::pi / 180.0);
  const double pixel = 2.0 * half_w / width;  // square pixels on the plane at distance 1
  const Eigen::Vector3d right = c.forward.cross(c.up);
  ViewPlane v;
  v.step_x = pixel * right;
  v.step_y = -pixel * c.up;
  v.corner = c.forward - half_w * right + (0.5 * pixel * height) * c.up;
  return v;
}

Eigen::Vector3d pixel_ray(const Camera& c, int width, int height, int px, int py) {
  const ViewPlane v = view_plane(c, width, height);
  return (v.corner + (px + 0.5) * v.step_x + (py + 0.5) * v.step_y).normalized();
}

}  // namespace endoproto::render
