#include "formats/volume.hpp"

#include <cassert>
#include <cmath>
#include <limits>

#include "formats/error.hpp"

namespace endoproto {

const char* pixel_type_name(PixelType t) {
  switch (t) {
    case PixelType::UInt8: return "uint8";
    case PixelType::Int16: return "int16";
    case PixelType::UInt16: return "uint16";
    case PixelType::Float32: return "float32";
  }
  return "?";
}

int pixel_type_bytes(PixelType t) {
  switch (t) {
    case PixelType::UInt8: return 1;
    case PixelType::Int16:
    case PixelType::UInt16: return 2;
    case PixelType::Float32: return 4;
  }
  return 0;
}

double Volume::value(std::int64_t linear) const {
  return std::visit(
      [linear](const auto& v) -> double {
        assert(linear >= 0 && static_cast<size_t>(linear) < v.size());
        return static_cast<double>(v[static_cast<size_t>(linear)]);
      },
      voxels);
}

std::vector<float> Volume::to_float32() const {
  return std::visit(
      [](const auto& v) {
        std::vector<float> out(v.size());
        for (size_t n = 0; n < v.size(); ++n) out[n] = static_cast<float>(v[n]);
        return out;
      },
      voxels);
}

Volume::Range Volume::value_range() const {
  Range r{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(), 0};
  std::visit(
      [&r](const auto& v) {
        using T = typename std::decay_t<decltype(v)>::value_type;
        if constexpr (std::is_floating_point_v<T>) {
          T lo = std::numeric_limits<T>::infinity(), hi = -lo;
          std::int64_t nans = 0;
          for (T x : v) {
            if (std::isnan(x)) { ++nans; continue; }
            lo = std::min(lo, x);
            hi = std::max(hi, x);
          }
          r = {double(lo), double(hi), nans};
        } else {
          T lo = std::numeric_limits<T>::max(), hi = std::numeric_limits<T>::lowest();
          for (T x : v) { lo = std::min(lo, x); hi = std::max(hi, x); }
          if (!v.empty()) r = {double(lo), double(hi), 0};
        }
      },
      voxels);
  return r;
}

Volume make_volume(const ImageGeometry& geometry, PixelType type) {
  Volume v;
  v.geometry = geometry;
  const auto n = static_cast<size_t>(geometry.voxel_count());
  switch (type) {
    case PixelType::UInt8: v.voxels = std::vector<std::uint8_t>(n); break;
    case PixelType::Int16: v.voxels = std::vector<std::int16_t>(n); break;
    case PixelType::UInt16: v.voxels = std::vector<std::uint16_t>(n); break;
    case PixelType::Float32: v.voxels = std::vector<float>(n); break;
  }
  return v;
}

void validate_volume(const Volume& v, std::string_view where) {
  v.geometry.validate(where);
  const size_t n = std::visit([](const auto& x) { return x.size(); }, v.voxels);
  if (static_cast<std::int64_t>(n) != v.geometry.voxel_count())
    fail(where, "voxels", std::to_string(n) + " values for " + std::to_string(v.geometry.voxel_count()) +
                              " voxels");
}

}  // namespace endoproto
