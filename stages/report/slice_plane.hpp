// A planar slice through a volume along one of the three patient planes, and its sampling.
//
// Planes are patient planes of the project frame (LPS, mm), whatever the scan's direction
// matrix, and are shown in the radiological convention:
//   axial     normal +z (S); image right = +x (patient Left), image down = +y (Posterior)
//   coronal   normal +y (P); image right = +x (Left),         image down = -z (Inferior)
//   sagittal  normal +x (L); image right = +y (Posterior),    image down = -z (Inferior)
// The image covers the bounding box of the voxel centres projected on the plane. Pixel (c, r)
// is centred on origin + c * pixel_mm * right + r * pixel_mm * down.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "formats/image_geometry.hpp"
#include "formats/volume.hpp"

namespace endoproto::report {

enum class PlaneKind { Axial, Coronal, Sagittal };

const char* plane_name(PlaneKind k);  // "axial", "coronal", "sagittal"

struct SlicePlane {
  PlaneKind kind = PlaneKind::Axial;
  Eigen::Vector3d origin_mm = Eigen::Vector3d::Zero();  // LPS centre of pixel (0, 0)
  Eigen::Vector3d right = Eigen::Vector3d::UnitX();      // LPS unit vector of +column
  Eigen::Vector3d down = Eigen::Vector3d::UnitY();       // LPS unit vector of +row
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();     // right x down, towards the viewer's back
  double pixel_mm = 1.0;
  int width = 0;
  int height = 0;

  Eigen::Vector3d world_from_pixel(double column, double row) const {
    return origin_mm + column * pixel_mm * right + row * pixel_mm * down;
  }
  // Continuous (column, row) of the projection of `p` on the plane.
  Eigen::Vector2d pixel_from_world(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = p - origin_mm;
    return {d.dot(right) / pixel_mm, d.dot(down) / pixel_mm};
  }
  // Signed distance of `p` from the plane along `normal`, mm.
  double offset_mm(const Eigen::Vector3d& p) const { return (p - origin_mm).dot(normal); }
};

// The plane of kind `kind` through `point_mm` over the volume described by `geometry`, with
// square pixels chosen so that the longer image side has `long_side_px` pixels (at least 2).
SlicePlane make_slice_plane(const ImageGeometry& geometry, PlaneKind kind, const Eigen::Vector3d& point_mm,
                            int long_side_px);

// Trilinear samples of `volume` at every pixel of `plane`, row-major; NaN where the pixel lies
// outside the box of voxel centres (by more than 1e-6 voxel).
std::vector<float> sample_slice(const Volume& volume, const SlicePlane& plane);

}  // namespace endoproto::report
