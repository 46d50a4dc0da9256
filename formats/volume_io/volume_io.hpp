// Reading and writing Volume files. The encoding is chosen from the path:
//   .mha .mhd           MetaImage (raw or zlib; .mhd with a separate data file)
//   .nii .nii.gz        NIfTI-1 and NIfTI-2 (qform/sform; RAS+ in the file, LPS in memory)
//   .nrrd .nhdr         NRRD (raw or gzip; "space directions"/"space origin", LPS or RAS space)
//   folder or glob      a stack of 2D slices (8/16-bit PNG or TIFF, multipage TIFF), natural sort
//   folder of .dcm      a DICOM series (GDCM), sorted by ImagePositionPatient
//   .dcm file           one DICOM file: an enhanced multi-frame volume, or a single slice
// Every reader returns geometry in LPS mm and validates sizes against ReadLimits before it
// allocates; every writer writes to a temporary name and renames.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "formats/limits.hpp"
#include "formats/volume.hpp"

namespace endoproto {

struct VolumeReadOptions {
  ReadLimits limits = default_limits();
  // Slice stacks only (they carry no geometry): voxel spacing, origin and direction to use.
  Eigen::Vector3d slice_spacing_mm{1.0, 1.0, 1.0};
  Eigen::Vector3d slice_origin_mm{0.0, 0.0, 0.0};
  // DICOM only: the series to read from a folder holding several (an export of a whole study):
  // its SeriesInstanceUID, its SeriesNumber or its SeriesDescription (letter case ignored), tried
  // in that order. Empty: the folder must hold one series. Refused on any other input.
  std::string dicom_series;
};

struct VolumeWriteOptions {
  bool compress = true;  // zlib for MetaImage, gzip for NRRD; NIfTI compression follows .nii.gz
};

// Dispatches on the path (see above). Throws FormatError naming the file and field.
Volume read_volume(const std::filesystem::path& path, const VolumeReadOptions& options = {});
// Writes .mha/.mhd, .nrrd/.nhdr, .nii/.nii.gz. Throws FormatError on an unsupported extension.
void write_volume(const std::filesystem::path& path, const Volume& volume,
                  const VolumeWriteOptions& options = {});

// The individual encodings.
Volume read_metaimage(const std::filesystem::path& path, const ReadLimits& limits = default_limits());
void write_metaimage(const std::filesystem::path& path, const Volume& v, bool compress = true);
Volume read_nifti(const std::filesystem::path& path, const ReadLimits& limits = default_limits());
void write_nifti(const std::filesystem::path& path, const Volume& v);
Volume read_nrrd(const std::filesystem::path& path, const ReadLimits& limits = default_limits());
// A NRRD file with its "key:=value" pairs, and for a 4D file whose first axis is a list ("kinds:
// list domain domain domain", "space directions: none (..) (..) (..)"; 3D Slicer's layered
// segmentations) one volume per element of that axis, each on the grid of the other three. A 3D
// file gives one volume. Up to 256 layers.
struct NrrdLayers {
  std::vector<Volume> layers;
  std::vector<std::pair<std::string, std::string>> key_values;  // in file order, untrimmed
};
NrrdLayers read_nrrd_layers(const std::filesystem::path& path, const ReadLimits& limits = default_limits());
void write_nrrd(const std::filesystem::path& path, const Volume& v, bool compress = true);
// `pattern`: a folder (every .png/.tif/.tiff in it, any letter case) or a glob such as
// "scan/slice_*.png" (* and ? in the file name only; of its matches, only .png/.tif/.tiff files
// are taken, and their content must be PNG or TIFF). Files are taken in natural order ("s2" before
// "s10"), the pages of a multipage TIFF in page order. i = image column, j = image row, k = slice;
// spacing and origin from `options`, identity direction. 8/16-bit unsigned, 16-bit signed and
// 32-bit float grey slices keep their type; RGB slices are accepted only when R = G = B.
Volume read_slice_stack(const std::filesystem::path& pattern, const VolumeReadOptions& options = {});
// Writes one 16-bit (uint16/int16 data) or 8-bit PNG per k into `folder` (created if needed), named
// slice_0000.png ... (more digits past 10000 slices), each atomically. int16 is stored offset by
// +32768, so reading the stack back gives uint16 = value + 32768. Geometry is not stored. Earlier
// slice_NNNN.png files beyond the new depth are removed; other files are left alone. float32
// volumes are refused (use a volume format).
void write_slice_stack(const std::filesystem::path& folder, const Volume& v);
// Every file in `folder` that GDCM parses as a grey image is part of a series (SeriesInstanceUID).
// Other files are skipped. A folder of several series is refused, listing each (number,
// description, columns x rows x slices, spacing, UID), unless `series` names one (see
// VolumeReadOptions::dicom_series); an unknown name is refused with the same listing.
// A series is either single-frame slices sharing Rows/Columns, PixelSpacing and orientation, or
// one multi-frame file (read_dicom_file). Slices (or frames) are ordered along the normal (row
// cosine x column cosine), which becomes k; i runs along the row cosine, j along the column
// cosine; origin = first slice's ImagePositionPatient (DICOM is LPS mm already). Uneven or tilted
// stacks are refused (tolerance: 0.01 mm or 1% of the spacing, whichever is larger).
// RescaleSlope/Intercept other than 1/0 give float32 modality values. Pixels in any transfer
// syntax GDCM decodes (native little or big endian, deflate, RLE, JPEG baseline and lossless,
// JPEG-LS, JPEG 2000) read the same.
Volume read_dicom_series(const std::filesystem::path& folder, const ReadLimits& limits = default_limits(),
                         const std::string& series = {});
// One DICOM file. An enhanced multi-frame image (Enhanced CT/MR Image Storage: a whole volume in
// one file) is placed frame by frame from its per-frame and shared functional groups (Plane
// Position, Plane Orientation, Pixel Measures, Pixel Value Transformation), its frames ordered
// along the normal and checked for even spacing as a series' slices are; one without that
// geometry is refused naming the missing sequence. A single-frame file is a volume of one slice.
// `series`, when given, must name the file's series.
Volume read_dicom_file(const std::filesystem::path& path, const ReadLimits& limits = default_limits(),
                       const std::string& series = {});

// True when `path` names something read_volume can read (used by endoproto-convert).
bool is_volume_path(const std::filesystem::path& path);

}  // namespace endoproto
