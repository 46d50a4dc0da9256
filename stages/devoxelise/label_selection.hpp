// One structure out of an existing segmentation, as a binary mask on its grid: label N of an
// integer label map (nnU-Net, TotalSegmentator: one value per structure, 0 the background), or a
// named segment of a 3D Slicer segmentation (formats/slicer_segmentation.hpp: a layer and a label
// value). The mask is uint8 0/1 on the map's grid (LPS mm), ready for mask_level_set.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "formats/slicer_segmentation.hpp"
#include "formats/volume.hpp"

namespace endoproto {

// Voxels of `labels` equal to `label`. Throws FormatError(where, "label", ...) when none is,
// listing (up to 20 of) the labels the map holds.
Volume label_mask(const Volume& labels, std::int64_t label, std::string_view where);

// The segment named `name` (exact match). Throws FormatError(where, "segment", ...) listing the
// file's segment names when none has that name, when two have it, or when the segment has no
// voxel.
Volume segment_mask(const LabelSegmentation& segmentation, const std::string& name, std::string_view where);

}  // namespace endoproto
