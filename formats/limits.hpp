// Sanity limits checked by every reader BEFORE it allocates, so a corrupt or hostile header can
// never make endoproto allocate unbounded memory.
#pragma once

#include <cstdint>

namespace endoproto {

struct ReadLimits {
  // Largest accepted voxel count of a volume or grid (2^30 voxels = 4 GiB as float32).
  std::int64_t max_voxels = std::int64_t{1} << 30;
  // Largest accepted size along one axis.
  std::int64_t max_axis = 1 << 16;
  // Largest accepted file or decompressed payload, in bytes (8 GiB).
  std::int64_t max_bytes = std::int64_t{8} << 30;
  // Largest accepted vertex / face / point count of a mesh or centreline.
  std::int64_t max_elements = std::int64_t{1} << 28;
};

// The limits in force unless a caller passes others.
inline const ReadLimits& default_limits() {
  static const ReadLimits limits;
  return limits;
}

}  // namespace endoproto
