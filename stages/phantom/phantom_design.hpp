// PhantomDesign: the analytic tubes of a phantom (LPS, mm) with every automatic shape parameter
// resolved, built from PhantomParams for a given grid (see phantom_params.hpp for the shapes).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "formats/image_geometry.hpp"
#include "stages/phantom/phantom_params.hpp"
#include "stages/phantom/tube_curve.hpp"

namespace endoproto {

struct PhantomDesign {
  PhantomShape shape = PhantomShape::STube;
  // One tube, or for the Y: trunk, branch 1, branch 2 (the branches start at the trunk's end).
  std::vector<TubeCurve> tubes;
  bool bifurcation = false;
  Eigen::Vector3d bifurcation_mm = Eigen::Vector3d::Zero();
  bool blind_end = false;  // the last tube ends inside the volume

  // Resolved shape parameters (0 where a shape has no such parameter).
  double bend_radius_mm = 0.0;
  double bend_angle_rad = 0.0;
  double helix_radius_mm = 0.0;
  double helix_pitch_mm = 0.0;
  double helix_turns = 0.0;
  // Length of the straight lead before the first curved piece (s-tube, helix): the curved part
  // of tube 0 starts at this arc length.
  double lead_mm = 0.0;
};

// Throws std::invalid_argument("FIELD: what") when the shape does not fit the grid (a bend
// radius below 1.5 tube radii, coils closer than the partial-volume band, a tube that leaves
// and re-enters the volume, an open end whose cap would be visible in the volume, ...).
PhantomDesign design_phantom(const PhantomParams& p, const ImageGeometry& geometry);

// The [s_in, s_out] interval of `tube` inside the box of voxel centres [lo, hi], refined to
// 1e-10 mm on the analytic curve. Throws std::invalid_argument when the curve is nowhere inside
// or enters the box more than once.
void tube_inside_interval(const TubeCurve& tube, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                          double& s_in, double& s_out);

}  // namespace endoproto
