// A smooth sub-voxel level set from a binary mask, so that a segmentation made elsewhere (a label
// map, a Slicer segment) gives a smooth surface rather than the staircase of its voxel faces.
//
// Method: Lempitsky (2010, "Surface extraction from binary volumes with higher-order
// smoothness", CVPR): the embedding function phi that minimises a higher-order smoothness
// energy, here 1/2 |L phi|^2 with L the discrete Laplacian in index units, subject to every
// voxel keeping its side, phi <= -margin inside the mask and phi >= +margin outside. It starts
// from the signed Euclidean distance between voxel centres less half a spacing (zero half-way
// between an inside and an outside centre) and is solved by projected gradient descent in a band of a few voxels
// around the boundary. The zero level set never crosses a voxel centre, so thresholding phi < 0
// gives back exactly the mask. Why second order: the first-order energies of Whitaker (2000,
// "Reducing aliasing artifacts in iso-surfaces of binary volumes") and Gibson's constrained
// surface nets (1998) minimise area, which pulls a convex structure onto its inside voxel
// centres (measured here: a voxelised ball lost 14 % of its volume and kept its stairs), while a
// linear phi costs nothing under |L phi|^2, so the surface settles half-way where the mask is
// flat and between the constraints where it bends. Index units smooth an anisotropic scan's
// coarse axis, where the stairs are tallest, as much as its fine ones.
//
// The field covers the mask's bounding box plus `margin_voxels` on every side (clipped to the
// mask's grid): a large label map holding a small structure gives a small level set. Units: mm
// (the signed distance's), LPS frame, the mask's direction and spacing.
#pragma once

#include "formats/volume.hpp"

namespace endoproto {

struct MaskLevelSetOptions {
  int iterations = 150;           // gradient steps
  double margin_fraction = 0.05;  // the constraint margin, as a fraction of the smallest spacing
  int band_voxels = 6;            // voxels updated: |signed distance| <= this many mean spacings
                                  // (the cube root of the voxel volume)
  int margin_voxels = 8;          // crop margin around the mask's bounding box
  int threads = 0;              // 0: all cores
};

// `mask`: non-zero inside. Returns a float32 volume, negative inside. Throws FormatError(where,
// "mask", ...) when the mask has no voxel set.
Volume mask_level_set(const Volume& mask, const MaskLevelSetOptions& options = {},
                      const std::string& where = "mask");

}  // namespace endoproto
