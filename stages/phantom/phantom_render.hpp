// Renders the MRI-like intensity volume of a phantom from the signed distance to its wall; the
// intensity model is documented with PhantomParams (phantom_params.hpp). Work is split over
// slices (k) between threads; each voxel's value depends only on its position and linear index,
// so the result is bit-identical for any thread count.
#pragma once

#include "formats/image_geometry.hpp"
#include "formats/volume.hpp"
#include "stages/phantom/phantom_params.hpp"
#include "stages/phantom/tube_distance.hpp"

namespace endoproto {

// `field` must have been built for the box of `geometry` with band partial_volume_band_mm(p).
Volume render_phantom_volume(const TubeDistanceField& field, const ImageGeometry& geometry, const PhantomParams& p);

}  // namespace endoproto
