// The frames of an enhanced multi-frame DICOM file (Enhanced CT/MR Image Storage and the like:
// one file holding a whole volume) as planes, each placed by its functional groups. Internal to
// the DICOM readers.
#pragma once

#include <gdcmDataSet.h>

#include <filesystem>
#include <vector>

#include "formats/volume_io/dicom_stack.hpp"

namespace endoproto::dicom {

// True when `ds` describes a multi-frame image: NumberOfFrames above 1, or functional groups.
bool is_multiframe(const gdcm::DataSet& ds, const PixelFormat& format);

// One plane per frame (in the file's frame order), its geometry from the Per-frame Functional
// Groups Sequence (5200,9230) item of the frame, else from the Shared Functional Groups Sequence
// (5200,9229): Plane Position (0020,9113) > ImagePositionPatient, Plane Orientation (0020,9116) >
// ImageOrientationPatient, Pixel Measures (0028,9110) > PixelSpacing, SpacingBetweenSlices or
// SliceThickness, Pixel Value Transformation (0028,9145) > RescaleSlope/Intercept (else the
// top-level rescale, else 1/0). A frame that cannot be placed throws FormatError naming the file
// and the missing sequence.
std::vector<Plane> multiframe_planes(const gdcm::DataSet& ds, const std::filesystem::path& path,
                                     const PixelFormat& format);

}  // namespace endoproto::dicom
