#include "formats/distance_grid_io.hpp"

#include <string>
#include <utility>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace endoproto {

DistanceGrid read_distance_grid(const std::filesystem::path& path, const ReadLimits& limits) {
  VolumeReadOptions options;
  options.limits = limits;
  Volume volume = read_volume(path, options);
  const std::string where = path.string();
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
  VolumeWriteOptions options;
  options.compress = compress;
  write_volume(path, volume, options);
}

}  // namespace endoproto
