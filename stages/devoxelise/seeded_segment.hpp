// Seeded lumen segmentation: the lumen of the duct that joins two or more seed points, separated
// from touching structures of similar intensity (on CT the vertebrae, kidneys, heart and veins).
//
// Method (in the spirit of VMTK's colliding fronts and ITK's fast marching, on a region of
// interest: the seeds' bounding box plus a margin):
//  1. intensity model: robust statistics (median, 1.4826 x MAD) of the voxels within a few mm of
//     each seed give its core window (median - 3 sigma .. + 5 sigma, widened to a quarter and a
//     half of its contrast to the background; or --window LO,HI) and its sub-voxel edge, half way
//     between its median and the background around it (half maximum); each path point takes
//     the nearest seeds' (IntensityModel);
//  2. inscribed radius D: the exact distance (mm) from each core-window voxel to the nearest voxel
//     outside the window;
//  3. minimal paths: one fast-marching (Dijkstra, 26-neighbour) front from the first seed with
//     cost 1 / (D^2 + eps) per mm, stopped once every other seed is reached; the paths back from
//     them are the duct's centre, which keeps to the thickest lumen and so avoids thin bridges;
//  4. local radius along the path: D there, median-filtered over 10 mm of arc;
//  5. the core region: window voxels reached from the path through voxels that lie (a) within
//     1.4 radii + one voxel of their nearest path point and (b) in the morphological opening of
//     the window by a ball of half that point's radius (a union of the balls that fit inside the
//     window), which cuts bridges thinner than the lumen and the stumps of thin branches;
//  6. the edge band: from the core, downhill into voxels between the edge level and the window,
//     at most edge_band_mm deep, within the radius bound (the lumen's blurred rim);
//  7. a short curvature flow of the region (its signed distance smoothed, thresholded at a tube's
//     own shrinking), which removes the rim's specks, threads and small handles;
//  8. the field phi (negative inside) for marching cubes: edge - I on the region and the dark
//     background (a sub-voxel half-maximum edge), positive on bright voxels left out (a cut half
//     way between voxel centres).
// Frames and units: seeds in LPS mm; radii and distances mm; intensities the scan's own.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "formats/image_geometry.hpp"

namespace endoproto {

struct SeededSegmentOptions {
  std::vector<Eigen::Vector3d> seeds_mm;             // LPS mm, >= 2; the first is the source
  std::optional<std::array<double, 2>> window;       // core window LO, HI; none: from the seeds
  double smooth_sigma_mm = 1.0;                      // Gaussian for the region's decisions
  double edge_sigma_voxels = 0.5;                    // lighter one for the edge (x smallest spacing)
  double seed_radius_mm = 3.0;                       // neighbourhood of each seed for statistics
  double window_sigmas = 3.0, window_sigmas_high = 5.0;         // core window (SeedWindow)
  double window_contrast_low = 0.25, window_contrast_high = 0.5;
  double margin_mm = 30.0;                           // region of interest beyond the seeds' box
  double radius_factor = 1.4;                        // radius bound: factor x local radius ...
  double opening_factor = 0.5;                       // opening ball: factor x local radius
  double edge_band_mm = 3.0;                         // deepest rim below the window
  double smooth_region_mm = 1.0;                     // curvature flow of the region (0 = none)
  int threads = 0;
  std::string where = "volume";
};

// One seed's intensity model: robust statistics of the voxels within seed_radius_mm of it and of
// the shell 4 x that .. 20 mm around it (the background), its window and its edge level.
struct SeedWindow {
  double median = 0.0, sigma = 0.0;  // sigma = 1.4826 x median absolute deviation
  double peak = 0.0;                 // 90th percentile
  double background = 0.0;
  double lo = 0.0, hi = 0.0;  // max(median - max(window_sigmas sigma, window_contrast_low contrast),
                              //     background + 0.6 contrast) ..
                              // median + max(window_sigmas_high sigma, window_contrast_high contrast),
                              // contrast = median - background; or --window
  double edge = 0.0;          // half maximum, (peak + background) / 2, at most lo
};

// The model: each path point takes the window and edge of its two nearest seeds, weighted by
// inverse distance (a lumen dims along the duct: a contrast bolus, an MR coil's falloff). The
// summary figures are the medians over the seeds; lo, hi the union of their windows (the path's
// search), edge their lowest.
struct IntensityModel {
  double median = 0.0, sigma = 0.0, background = 0.0;
  double lo = 0.0, hi = 0.0, edge = 0.0;
  bool window_given = false;
  std::vector<SeedWindow> seeds;
};

struct SeededSegmentReport {
  IntensityModel model;
  std::array<std::int64_t, 3> roi_begin{0, 0, 0}, roi_size{0, 0, 0};  // scan voxels
  std::int64_t window_voxels = 0, core_voxels = 0, edge_voxels = 0;
  std::int64_t path_voxels = 0;
  double path_length_mm = 0.0;
  double radius_min_mm = 0.0, radius_median_mm = 0.0, radius_max_mm = 0.0;  // along the path
};

// The signed field on the scan grid (negative inside; positive outside the region of
// interest) whose negative set is the seeded lumen, one 26-connected set holding every seed:
// segment_lumen with the first seed then keeps exactly it. `intensities` are the raw scan's
// (float32, i fastest). Throws FormatError(options.where, "seeds[n]", ...) for a seed outside the
// scan or whose neighbourhood is no bright lumen (not above its surroundings, or outside the
// window), and for seeds that no lumen joins; ("window") for an empty or reversed window.
std::vector<float> seeded_lumen_field(const std::vector<float>& intensities, const ImageGeometry& scan,
                                      const SeededSegmentOptions& options, SeededSegmentReport* report);

}  // namespace endoproto
