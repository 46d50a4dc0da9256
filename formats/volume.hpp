// Volume: a scalar 3D image placed in the project frame (LPS, mm).
// Voxels are stored i fastest, then j, then k, in one of four element types. Readers map other
// file element types onto these: int8 -> int16, uint32/int32/float64 -> float32 (exact for
// |value| < 2^24; wider integers lose precision, which medical scalar data does not reach).
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "formats/image_geometry.hpp"

namespace endoproto {

enum class PixelType { UInt8, Int16, UInt16, Float32 };

const char* pixel_type_name(PixelType t);  // "uint8", "int16", "uint16", "float32"
int pixel_type_bytes(PixelType t);

struct Volume {
  ImageGeometry geometry;
  std::variant<std::vector<std::uint8_t>, std::vector<std::int16_t>, std::vector<std::uint16_t>,
               std::vector<float>>
      voxels;

  PixelType pixel_type() const { return static_cast<PixelType>(voxels.index()); }
  std::int64_t voxel_count() const { return geometry.voxel_count(); }

  // Value at a linear index, as double (no bounds check beyond an assert).
  double value(std::int64_t linear) const;
  double value(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return value(geometry.linear_index(i, j, k));
  }

  // All voxels converted to float32 (a copy unless already float32 and moved-from by the caller).
  std::vector<float> to_float32() const;

  // Minimum and maximum voxel value; NaNs are skipped and counted.
  struct Range { double min, max; std::int64_t nan_count; };
  Range value_range() const;

  template <class T> const std::vector<T>& as() const { return std::get<std::vector<T>>(voxels); }
  template <class T> std::vector<T>& as() { return std::get<std::vector<T>>(voxels); }
};

// A volume of the given geometry and type, zero-filled. Geometry must already be validated.
Volume make_volume(const ImageGeometry& geometry, PixelType type);

// Throws FormatError(where, ...) when the geometry is invalid or the voxel buffer size does not
// match the geometry.
void validate_volume(const Volume& v, std::string_view where);

}  // namespace endoproto
