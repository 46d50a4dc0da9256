// Signed Euclidean distance transforms on a regular grid (mm, honouring anisotropic spacing),
// negative inside the lumen.
//
// The kernel is the exact, linear-time, separable distance transform of Felzenszwalb and
// Huttenlocher (2012: lower envelope of parabolas, one pass per axis; the first pass, along a
// row, reduces to the previous or next seed), extended to carry the index of the nearest seed
// (a feature transform), which is what lets it propagate exact distances. Where a set of grid
// points already holds exact signed distances d(q) and closest surface points c(q) (the narrow
// band around the wall, narrow_band.hpp), every other point p takes, from the band point q
// nearest to it, the smaller of two upper bounds of its distance: |p - q| + |d(q)| and
// |p - c(q)| (also with the band seeds of its two neighbours along the last axis). Both are
// exact when q lies on p's normal; the nearest lattice point may sit beside it, which costs
// l^2 / 2|p - q| for a lateral offset l: a fraction of a voxel (at most 0.4 voxel in the
// tests), where a binary transform between voxel centres errs by half a voxel and more.
// Both sides are solved in one float buffer: the points that need a value from the outside
// transform and those that need one from the inside transform are disjoint, so each slot holds,
// during the passes, the seed encoding of the one transform it belongs to (band points hold
// their index into BandPoints).
//
// Memory: the distance buffer (4 bytes per point, reused for seed indices), the class bytes and
// the band points (24 bytes each).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "formats/image_geometry.hpp"
#include "stages/devoxelise/parallel.hpp"

namespace endoproto {

// Class bits of a grid point.
constexpr std::uint8_t kGridInside = 1;  // inside the lumen
constexpr std::uint8_t kGridExact = 2;   // a band point: its exact distance is known (BandPoints)

// Grid points with exact values, in ascending grid order.
struct BandPoints {
  std::vector<std::int64_t> index;          // linear grid index; cls has kGridExact there
  std::vector<float> distance_mm;           // exact signed distance
  std::vector<Eigen::Vector3f> closest_mm;  // closest surface point, LPS mm
};

// Fills `distance` (resized to the grid) at every point. Band points get their exact value.
// Another outside point p finds its nearest seed q among inside and band points (exact EDT in
// mm); an inside point among outside and band points. When q is a band point, the value is
// +-|p - c(q)| (sign of p's side); otherwise +-|p - q|, which with no band at all is the
// classic signed transform between voxel centres: distance to the nearest inside centre
// outside, minus the distance to the nearest outside centre inside. A point with no seed at
// all gets +-infinity. Sizes up to 65535 per axis and 2^32 - 1 points.
struct DistanceStats {
  double min_mm = 0.0, max_mm = 0.0;  // over the finite values
  std::int64_t unseeded = 0;          // points left at +-infinity (no seed on their side)
};
DistanceStats propagate_signed_distance(const ImageGeometry& grid, const std::vector<std::uint8_t>& cls,
                                        const BandPoints& band, std::vector<float>& distance, int threads,
                                        const ProgressFn& progress = {});

// Classic signed EDT of a 0/1 mask on `grid` (see above), for tests and comparisons.
std::vector<float> signed_edt(const std::vector<std::uint8_t>& inside, const ImageGeometry& grid,
                              int threads);

// The distance grid's placement for a scan: the same direction, covering the scan's voxel
// centres plus one voxel on every side (the padding layer in which the surface is closed), at
// the scan's own spacing or at an isotropic `spacing_mm`. With the scan's spacing it is exactly
// the padded scan grid: grid point (i, j, k) is padded voxel (i, j, k).
ImageGeometry distance_grid_geometry(const ImageGeometry& scan, std::optional<double> spacing_mm);

}  // namespace endoproto
