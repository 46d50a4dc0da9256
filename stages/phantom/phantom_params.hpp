// PhantomParams: everything that defines a synthetic MRI-like duct phantom with known truth.
//
// Placement: the volume has identity direction and is centred on LPS (0, 0, 0), which is also
// the centre of the shape; voxel (i, j, k) sits at ((i - (nx-1)/2) sx, (j - (ny-1)/2) sy,
// (k - (nz-1)/2) sz) mm. With h = half the extent between the outermost voxel centres, the
// shapes are (all in LPS mm, z = the k axis):
//   s-tube         straight along +z, then two opposite circular arcs in the x-z plane (bend
//                  radius Rb, angle a each: first towards +x, then back), then straight along +z.
//                  The S is point-symmetric about the origin.
//   helix          circular helix about the z axis: radius R, pitch p, `turns` turns, from
//                  (R, 0, -turns p / 2) at phase 0 to z = +turns p / 2; straight tangent leads at
//                  both ends carry it out through the side of the volume.
//   taper          straight along +z; radius radius_mm at z = -hz and radius2_mm at z = +hz,
//                  linear in z (and extrapolated beyond the volume).
//   y-bifurcation  trunk of radius_mm along +z from below up to the bifurcation point (0, 0, 0);
//                  branch 1 (radius2_mm) and branch 2 (radius3_mm) leave it along +z, turn by an
//                  arc (Rb, a) towards +x and -x respectively, and run straight out of the volume,
//                  unless blind_end: then branch 2 stops inside with a rounded cap.
// Every open end runs out of the volume, so the duct's openings lie on the volume border.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "formats/image_geometry.hpp"
#include "formats/volume.hpp"

namespace endoproto {

enum class PhantomShape { STube, Helix, Taper, YBifurcation };
enum class NoiseModel { Gaussian, Rician };

const char* phantom_shape_name(PhantomShape s);  // "s-tube", "helix", "taper", "y-bifurcation"
std::optional<PhantomShape> parse_phantom_shape(std::string_view text);
const char* noise_model_name(NoiseModel m);       // "gaussian", "rician"
std::optional<NoiseModel> parse_noise_model(std::string_view text);

struct PhantomParams {
  PhantomShape shape = PhantomShape::STube;

  // Grid.
  std::array<std::int64_t, 3> size{128, 128, 128};  // voxels along i, j, k
  Eigen::Vector3d spacing_mm{0.5, 0.5, 0.5};

  // Radii (mm). radius_mm: tube of the s-tube and helix, taper radius at z = -hz, Y trunk.
  // radius2_mm: taper radius at z = +hz, Y branch 1. radius3_mm: Y branch 2.
  double radius_mm = 4.0;
  double radius2_mm = 3.0;
  double radius3_mm = 2.5;

  // Shape. A value of 0 means "chosen from the volume extent" (PhantomDesign reports the value used).
  double bend_radius_mm = 0.0;   // s-tube and Y arcs; auto: 0.6 hz / sin(angle) (s-tube), 0.5 hz (Y)
  double bend_angle_deg = 0.0;   // auto: 60 (s-tube), 45 (Y)
  double helix_radius_mm = 0.0;  // auto: 0.35 min(hx, hy)
  double helix_pitch_mm = 0.0;   // auto: 1.2 hz / turns (the coils fill 60% of the z extent)
  double helix_turns = 2.0;
  bool blind_end = false;        // Y only: branch 2 ends inside the volume with a hemispherical cap

  // Intensity model: I = bias(x) * (background + (lumen - background) * pv(d(x))) + noise, with d
  // the signed distance to the wall (negative inside) and pv the partial-volume fraction:
  //   pv_sigma_mm > 0: pv = 0.5 erfc(d / (sqrt(2) pv_sigma_mm)), a Gaussian point-spread function
  //                    applied to a locally flat wall; the 50% level is exactly the wall.
  //   pv_sigma_mm = 0: hard wall box-filtered over the voxel: pv = fraction of
  //                    supersampling^3 sub-voxel points inside.
  //   pv_sigma_mm < 0: half the largest spacing (the default).
  double lumen = 1000.0;
  double background = 100.0;
  double pv_sigma_mm = -1.0;
  int supersampling = 4;
  // Multiplicative smooth bias: a random (from seed) second-order polynomial of the normalised
  // position, scaled into [1 - bias_amplitude, 1 + bias_amplitude]. 0 = none.
  double bias_amplitude = 0.1;
  // Additive noise of standard deviation noise_sigma (intensity units), drawn per voxel from a
  // counter-based hash of (seed, linear index): identical for any thread count. Rician: the
  // magnitude of (signal + n1, n2), as in magnitude MR images.
  double noise_sigma = 20.0;
  NoiseModel noise_model = NoiseModel::Gaussian;
  std::uint64_t seed = 1;
  PixelType pixel_type = PixelType::Float32;  // Float32 or UInt16 (rounded, clamped to 0..65535)

  // Truth centreline sampling step along the curve (mm).
  double truth_step_mm = 0.25;

  // Worker threads for the volume; 0 = one per hardware thread.
  int threads = 0;
};

// Throws std::invalid_argument("FIELD: what") on a parameter out of its range (FIELD is the
// command-line option name, e.g. "radius2"), and FormatError for a grid beyond ReadLimits.
void validate_phantom_params(const PhantomParams& p);

// The grid described above (identity direction, centred on the origin).
ImageGeometry phantom_geometry(const PhantomParams& p);

// Partial-volume sigma actually used (resolves the negative default).
double effective_pv_sigma_mm(const PhantomParams& p);

// Distance beyond the wall past which a voxel is rendered as pure background: 6 sigma for the
// erfc edge (pv < 1e-9 there), half the voxel diagonal for the box-filtered hard wall.
double partial_volume_band_mm(const PhantomParams& p);

}  // namespace endoproto
