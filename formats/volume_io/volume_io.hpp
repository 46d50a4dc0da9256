// Reading and writing Volume files. The encoding is chosen from the path:
//   .mha .mhd           MetaImage (raw or zlib; .mhd with a separate data file)
//   .nii .nii.gz        NIfTI-1 and NIfTI-2 (qform/sform; RAS+ in the file, LPS in memory)
//   .nrrd .nhdr         NRRD (raw or gzip; "space directions"/"space origin", LPS or RAS space)
//   folder or glob      a stack of 2D slices (8/16-bit PNG or TIFF, multipage TIFF), natural sort
//   folder of .dcm      a DICOM series (GDCM), sorted by ImagePositionPatient
// Every reader returns geometry in LPS mm and validates sizes against ReadLimits before it
// allocates; every writer writes to a temporary name and renames.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "formats/limits.hpp"
#include "formats/volume.hpp"

namespace endoproto {

struct VolumeReadOptions {
  ReadLimits limits = default_limits();
  // Slice stacks only (they carry no geometry): voxel spacing, origin and direction to use.
  Eigen::Vector3d slice_spacing_mm{1.0, 1.0, 1.0};
  Eigen::Vector3d slice_origin_mm{0.0, 0.0, 0.0};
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
void write_nrrd(const std::filesystem::path& path, const Volume& v, bool compress = true);
// `pattern`: a folder (every .png/.tif/.tiff in it) or a glob such as "scan/slice_*.png".
Volume read_slice_stack(const std::filesystem::path& pattern, const VolumeReadOptions& options = {});
// Writes one 16-bit (uint16/int16 data, int16 offset by 32768) or 8-bit PNG per k into `folder`,
// named slice_0000.png ...; float32 volumes are refused (use a volume format).
void write_slice_stack(const std::filesystem::path& folder, const Volume& v);
Volume read_dicom_series(const std::filesystem::path& folder, const ReadLimits& limits = default_limits());

// True when `path` names something read_volume can read (used by endoproto-convert).
bool is_volume_path(const std::filesystem::path& path);

}  // namespace endoproto
