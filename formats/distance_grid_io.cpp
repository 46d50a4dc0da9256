#include "formats/distance_grid_io.hpp"

#include <string>
#include <utility>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace endoproto {

// The encodings are called directly, not through read_volume/write_volume: those also reach the
// DICOM (GDCM) and slice-stack (OpenCV) readers, and a program that links them loads about a
// hundred shared libraries and GDCM's dictionary at start-up (over 100 ms of a centreline run).
// A signed distance in mm has no DICOM or PNG-slice form.
DistanceGrid read_distance_grid(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const std::string ext = file_extension(path);
  Volume volume;
  if (ext == ".mha" || ext == ".mhd") volume = read_metaimage(path, limits);
  else if (ext == ".nrrd" || ext == ".nhdr") volume = read_nrrd(path, limits);
  else if (ext == ".nii" || ext == ".nii.gz" || ext == ".hdr") volume = read_nifti(path, limits);
  else
    fail(where, "extension",
         "'" + ext + "' is not a distance grid encoding endoproto reads (.mha .mhd .nrrd .nhdr .nii .nii.gz .hdr)");
  validate_volume(volume, where);
  DistanceGrid grid;
  grid.geometry = volume.geometry;
  if (volume.pixel_type() == PixelType::Float32)
    grid.distance_mm = std::move(volume.as<float>());
  else
    grid.distance_mm = volume.to_float32();
  validate_distance_grid(grid, where);
  return grid;
}

void write_distance_grid(const std::filesystem::path& path, const DistanceGrid& grid, bool compress) {
  const std::string where = path.string();
  const std::string ext = file_extension(path);
  if (ext != ".mha" && ext != ".mhd" && ext != ".nrrd" && ext != ".nhdr")
    fail(where, "extension",
         "'" + ext + "' is not a distance grid encoding (use .mha, .mhd, .nrrd or .nhdr)");
  validate_distance_grid(grid, where);
  Volume volume;
  volume.geometry = grid.geometry;
  volume.voxels = grid.distance_mm;
  if (ext == ".mha" || ext == ".mhd") write_metaimage(path, volume, compress);
  else write_nrrd(path, volume, compress);
}

}  // namespace endoproto
