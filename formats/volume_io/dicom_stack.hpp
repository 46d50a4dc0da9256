// The planes of a DICOM volume - the single-frame slices of a series, or the frames of one
// multi-frame file - placed in 3D by their ImagePositionPatient and ImageOrientationPatient, and
// stacked into a Volume. DICOM's patient frame is LPS in mm, the project frame, so positions and
// cosines are taken as they are. Internal to the DICOM readers.
#pragma once

#include <gdcmDataSet.h>

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "formats/image_geometry.hpp"
#include "formats/limits.hpp"
#include "formats/volume.hpp"

namespace endoproto::dicom {

// The image pixel module of a file (every plane of a file shares it).
struct PixelFormat {
  unsigned rows = 0, columns = 0, frames = 1;
  unsigned bits_allocated = 0, bits_stored = 0, pixel_representation = 0;
};

struct Plane {
  std::filesystem::path path;  // the file holding the plane's pixels
  std::string name;            // in messages: the file's name, or "frame 3 of NAME"
  unsigned frame = 0;          // index of the plane's frame in the file's pixel data
  PixelFormat format;
  Eigen::Vector3d position{0, 0, 0};                             // LPS mm of the first pixel's centre
  Eigen::Vector3d row_cosine{1, 0, 0}, column_cosine{0, 1, 0};   // LPS unit vectors along a row (i), a column (j)
  double row_spacing = 0, column_spacing = 0;  // PixelSpacing: between rows (j), between columns (i), mm
  double slope = 1.0, intercept = 0.0;         // modality value = slope * stored + intercept
  double spacing_hint = 0.0;  // SpacingBetweenSlices or SliceThickness, mm, for a one-plane volume
  double along_normal = 0.0;
};

// Rows, Columns, NumberOfFrames, SamplesPerPixel (grey only), BitsAllocated (8, 16 or 32),
// BitsStored and PixelRepresentation of `ds`. Throws FormatError naming `where` and the field.
PixelFormat read_pixel_format(const gdcm::DataSet& ds, const std::string& where);

// Each reads its attribute from `ds` into `plane` and returns false when it is absent; a present
// but malformed value throws FormatError naming `where` and `prefix` + the attribute's name.
bool read_position(const gdcm::DataSet& ds, const std::string& where, const std::string& prefix, Plane& plane);
bool read_orientation(const gdcm::DataSet& ds, const std::string& where, const std::string& prefix, Plane& plane);
// PixelSpacing, and SpacingBetweenSlices or SliceThickness as the one-plane spacing hint.
bool read_pixel_spacing(const gdcm::DataSet& ds, const std::string& where, const std::string& prefix, Plane& plane);
// RescaleSlope and RescaleIntercept (either may be absent: 1 and 0).
void read_rescale(const gdcm::DataSet& ds, const std::string& where, const std::string& prefix, Plane& plane);

struct Stack {
  ImageGeometry geometry;
  PixelType type = PixelType::Float32;
  std::vector<Plane> planes;  // in order along the normal: plane k is voxel slice k
};

// Checks that the planes agree on what a regular grid needs (size, pixel format, orientation,
// pixel spacing), sorts them along the normal (row cosine x column cosine), refuses duplicates,
// uneven gaps and sheared stacks (tolerance: 0.01 mm or 1% of the spacing, whichever is larger),
// and gives the grid: i along the row cosine, j along the column cosine, k along the normal,
// origin = the first plane's position. The voxel type keeps the stored type (uint8, int16, uint16)
// unless a plane's rescale is not 1/0 (float32 modality values). Validated against `limits`,
// voxel bytes included, before anything is decoded. `where` names the volume in messages.
Stack stack_planes(std::vector<Plane> planes, const std::string& where, const ReadLimits& limits);

// Decodes every file of the stack once (GDCM, any transfer syntax it decodes) and fills the
// volume. Throws FormatError naming the file when its pixels do not decode to its header's format.
Volume read_stack_voxels(const Stack& stack);

}  // namespace endoproto::dicom
