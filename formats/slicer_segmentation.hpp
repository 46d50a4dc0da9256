// A 3D Slicer segmentation (.seg.nrrd): label volumes and the segments they hold.
//
// Slicer writes a NRRD whose header carries, for segment K = 0, 1, ..., the key/values
// "SegmentK_ID", "SegmentK_Name", "SegmentK_LabelValue" and "SegmentK_Layer" (and colour,
// extent and terminology, ignored here). Segments that do not overlap share a layer, each with
// its own label value: the file is then a 3D label map. Overlapping segments go to separate
// layers: the file is 4D with the layers on its first axis ("kinds: list domain domain
// domain"). Files from Slicer 4.10 and older have neither LabelValue nor Layer: one 0/1 layer
// per segment, which is what the defaults below give (layer K of a 4D file, label value 1).
// The voxel grid is the NRRD's own (Slicer crops it to the segments' extent and sets "space
// origin" accordingly), in LPS mm like every volume.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "formats/limits.hpp"
#include "formats/volume.hpp"

namespace endoproto {

struct SegmentInfo {
  std::string id;                 // "SegmentK_ID" (empty when absent)
  std::string name;               // "SegmentK_Name"
  int layer = 0;                  // index into LabelSegmentation::layers
  std::int64_t label_value = 1;   // voxels of the layer with this value belong to the segment
};

struct LabelSegmentation {
  std::vector<Volume> layers;         // integer volumes (uint8, int16, uint16), one grid
  std::vector<SegmentInfo> segments;  // in K order
};

// Reads a .seg.nrrd. Throws FormatError(file, field) on a bad NRRD, a float voxel type
// ("type"), no segment ("Segment0_Name"), a segment without a name, with a layer outside the
// file's layers or a label value that is not a positive integer of the voxel type
// ("SegmentK_Name", "SegmentK_Layer", "SegmentK_LabelValue"). At most 10000 segments.
LabelSegmentation read_slicer_segmentation(const std::filesystem::path& path,
                                           const ReadLimits& limits = default_limits());

}  // namespace endoproto
