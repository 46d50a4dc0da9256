// Reading and writing DistanceGrid files: a scalar volume of signed distances in mm (negative
// inside the lumen), geometry in the project frame (LPS, mm), stored as float32 MetaImage
// (.mha/.mhd) or NRRD (.nrrd/.nhdr) through formats/volume_io/volume_io.hpp.
#pragma once

#include <filesystem>

#include "formats/distance_grid.hpp"
#include "formats/limits.hpp"

namespace endoproto {

// Reads the file encodings read_volume reads (.mha .mhd .nrrd .nhdr .nii .nii.gz .hdr; not its
// DICOM folders and slice stacks, whose GDCM and OpenCV readers a grid reader should not load);
// integer voxel types are converted to float32 (a grid written by another tool in uint8/int16 mm
// steps is still a valid, if coarse, distance field). Throws
// FormatError naming the file and field, including non-finite voxels with their index:
// "grid.nrrd: voxels: NaN at (12, 4, 7)".
DistanceGrid read_distance_grid(const std::filesystem::path& path,
                                const ReadLimits& limits = default_limits());

// Writes a float32 volume to .mha/.mhd/.nrrd/.nhdr (other extensions are refused: NIfTI stores
// the direction as a float32 quaternion and would not give the grid back exactly). The grid is
// validated first, so no file with NaN or a wrong voxel count is ever written; the write is
// atomic (temporary name, then rename).
void write_distance_grid(const std::filesystem::path& path, const DistanceGrid& grid,
                         bool compress = true);

}  // namespace endoproto
