// Dispatch of read_volume / write_volume on the path: folder, glob or extension.
#include "formats/volume_io/volume_io.hpp"

#include <cstring>
#include <fstream>
#include <string>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/volume_io/raw_voxels.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

bool is_glob(const fs::path& path) { return path.string().find_first_of("*?") != std::string::npos; }

// DICOM Part 10 files carry "DICM" at byte 128; many series also drop the .dcm extension.
bool has_dicm_preamble(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  char buf[132];
  if (!in.read(buf, sizeof buf)) return false;
  return std::memcmp(buf + 128, "DICM", 4) == 0;
}

bool folder_holds_dicom(const fs::path& folder) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    std::error_code type_ec;
    if (!entry.is_regular_file(type_ec)) continue;
    if (file_extension(entry.path()) == ".dcm" || has_dicm_preamble(entry.path())) return true;
  }
  return false;
}

const char* const kReadable =
    ".mha .mhd .nrrd .nhdr .nii .nii.gz .hdr .dcm, a folder of slices or DICOM files, or a glob";

}  // namespace

Volume read_volume(const fs::path& path, const VolumeReadOptions& options) {
  std::error_code ec;
  const bool folder = !is_glob(path) && fs::is_directory(path, ec);
  const std::string ext = file_extension(path);
  if (folder && folder_holds_dicom(path)) return read_dicom_series(path, options.limits, options.dicom_series);
  if (!folder && !is_glob(path) && (ext == ".dcm" || (fs::is_regular_file(path, ec) && has_dicm_preamble(path))))
    return read_dicom_file(path, options.limits, options.dicom_series);
  if (!options.dicom_series.empty())
    fail(path.string(), "--series", "chooses a DICOM series, and this input is not DICOM");
  if (folder || is_glob(path)) return read_slice_stack(path, options);
  if (ext == ".mha" || ext == ".mhd") return read_metaimage(path, options.limits);
  if (ext == ".nrrd" || ext == ".nhdr") return read_nrrd(path, options.limits);
  if (ext == ".nii" || ext == ".nii.gz" || ext == ".hdr") return read_nifti(path, options.limits);
  fail(path.string(), "extension",
       quote(ext) + " is not a volume encoding endoproto reads (" + kReadable + ")");
}

void write_volume(const fs::path& path, const Volume& volume, const VolumeWriteOptions& options) {
  const std::string ext = file_extension(path);
  if (ext == ".mha" || ext == ".mhd") return write_metaimage(path, volume, options.compress);
  if (ext == ".nrrd" || ext == ".nhdr") return write_nrrd(path, volume, options.compress);
  if (ext == ".nii" || ext == ".nii.gz") return write_nifti(path, volume);
  fail(path.string(), "extension",
       quote(ext) + " is not a volume encoding endoproto writes (.mha .mhd .nrrd .nhdr .nii .nii.gz)");
}

bool is_volume_path(const fs::path& path) {
  if (is_glob(path)) return true;
  std::error_code ec;
  if (fs::is_directory(path, ec)) return true;
  const std::string ext = file_extension(path);
  for (const char* e : {".mha", ".mhd", ".nrrd", ".nhdr", ".nii", ".nii.gz", ".hdr", ".dcm"})
    if (ext == e) return true;
  return false;
}

}  // namespace endoproto
