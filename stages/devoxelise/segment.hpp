// Segmentation of the lumen on the scan grid: intensities -> signed field -> one binary lumen.
//
// The intensities become a signed field phi that is NEGATIVE INSIDE the lumen (phi = iso - I for
// a bright lumen, I - iso for a level set or a dark lumen), so the rest of the stage has a single
// convention. The lumen is the 26-connected component of {phi < 0} that holds the seed (or the
// largest one), with its holes filled: background voxels not 6-connected to the border.
// (26, 6) is a pair of digital connectivities under which a set and its complement have a
// well-defined common boundary; the iso-surface (isosurface.hpp) realises the same pair, so the
// surface of one filled component is exactly one closed 2-manifold.
//
// Units: seeds in the project frame (LPS, mm), sigma in mm; the grid is the scan's own.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "formats/image_geometry.hpp"
#include "formats/volume.hpp"

namespace endoproto {

enum class InsideSide {
  Above,  // lumen brighter than the iso value (MR/CT angiography)
  Below,  // lumen below the iso value (a level set, negative inside, at iso 0)
};

// A mask on the scan grid padded with one layer of background voxels on every side: scan voxel
// (i, j, k) is padded voxel (i + 1, j + 1, k + 1). The padding closes the duct where it leaves
// the scan, gives hole filling a border to start from and spares the iso-surface bounds tests.
struct PaddedMask {
  std::array<std::int64_t, 3> size{0, 0, 0};  // scan size + 2 along each axis
  std::vector<std::uint8_t> inside;           // 1 = lumen, 0 = not; i fastest; padding is 0

  std::int64_t index(std::int64_t pi, std::int64_t pj, std::int64_t pk) const {
    return pi + size[0] * (pj + size[1] * pk);
  }
  // The unpadded mask as a uint8 volume (0/1) on `scan`, the geometry it was built from.
  Volume to_volume(const ImageGeometry& scan) const;
};

// phi = iso - value (Above) or value - iso (Below), in place, in parallel.
void to_signed_field(std::vector<float>& values, double iso, InsideSide inside, int threads);

// Separable Gaussian filter in place; sigma in mm, converted per axis with the spacing (so an
// anisotropic scan is smoothed isotropically in space). Kernel radius ceil(3 sigma) voxels,
// normalised; the border value is replicated. sigma_mm <= 0 leaves the values unchanged.
void gaussian_smooth(std::vector<float>& values, const ImageGeometry& geometry, double sigma_mm,
                     int threads);

// Otsu (1979): the threshold that maximises the between-class variance of a `bins`-bin
// histogram over [min, max] of the values. Returns a value between the two classes' bins.
double otsu_threshold(const std::vector<float>& values, int bins = 1024);

struct SegmentOptions {
  std::optional<Eigen::Vector3d> seed_mm;  // LPS mm; none: keep the largest component
  int threads = 0;
  std::string where = "volume";  // names the input in error messages
};

struct SegmentCounts {
  std::int64_t threshold_voxels = 0;  // voxels with phi < 0
  std::int64_t components = 0;        // 26-connected components among them
  std::int64_t component_voxels = 0;  // voxels of the kept component
  std::int64_t hole_voxels = 0;       // background voxels enclosed by it, filled
  std::int64_t kept_voxels = 0;       // component + holes: the lumen mask
  std::array<std::int64_t, 3> seed_voxel{-1, -1, -1};  // scan index of the seed voxel, if any
};

struct Segmentation {
  PaddedMask mask;
  SegmentCounts counts;
};

// Thresholds phi < 0, keeps one 26-connected component and fills its holes. With a seed, the
// component holding the voxel nearest to the seed; when that voxel is background, the nearest
// lumen voxel among its 26 neighbours. Throws FormatError(options.where, ...) when no voxel is
// inside ("iso"), or the seed lies outside the scan or in no component ("seed").
Segmentation segment_lumen(const std::vector<float>& phi, const ImageGeometry& geometry,
                           const SegmentOptions& options);

}  // namespace endoproto
