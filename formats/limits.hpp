// Sanity limits checked by every reader BEFORE it allocates, so a corrupt or hostile header can
// never make endoproto allocate unbounded memory.
#pragma once

#include <cstdint>
#include <string>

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
  // Where max_voxels comes from when a program lowered it (a memory budget, say); appended to a
  // refusal so that the user knows which setting to change. Empty: the built-in sanity limit.
  std::string max_voxels_origin;
};

namespace detail {
inline ReadLimits& default_limits_storage() {
  static ReadLimits limits;
  return limits;
}
}  // namespace detail

// The limits in force unless a caller passes others.
inline const ReadLimits& default_limits() { return detail::default_limits_storage(); }

// Replaces the default limits. For a program's start-up (stages/common applies the memory
// budget), before anything is read: readers copy the defaults when they are called.
inline void set_default_limits(const ReadLimits& limits) { detail::default_limits_storage() = limits; }

}  // namespace endoproto
