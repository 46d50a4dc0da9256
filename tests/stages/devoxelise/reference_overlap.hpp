// Overlap of a lumen mask with a reference level set's lumen (< 0), counted where the reference
// speaks: the voxels within band_mm of its lumen (our own exact EDT, checked against brute force
// in test_devoxelise_distance). For the real-data tests against VMTK's segmentation.
#pragma once

#include <cstdint>
#include <vector>

#include "formats/volume.hpp"
#include "stages/devoxelise/signed_distance.hpp"

namespace devox_test {

struct Overlap {
  double dice = 0.0, recall = 0.0;
};

// `mask`: uint8 0/1; `levelset`: float32 on the same grid, negative inside.
inline Overlap overlap_near_reference(const endoproto::Volume& mask, const endoproto::Volume& levelset, double band_mm) {
  const auto& g = levelset.geometry;
  std::vector<std::uint8_t> ref(static_cast<size_t>(g.voxel_count()));
  const auto& ls = levelset.as<float>();
  for (size_t n = 0; n < ref.size(); ++n) ref[n] = ls[n] < 0.0f;
  const std::vector<float> d = endoproto::signed_edt(ref, g, 2);
  const auto& ours = mask.as<std::uint8_t>();
  std::int64_t both = 0, n_ours = 0, n_ref = 0;
  for (size_t n = 0; n < ref.size(); ++n) {
    if (d[n] > band_mm) continue;
    both += ours[n] && ref[n];
    n_ours += ours[n];
    n_ref += ref[n];
  }
  return {2.0 * double(both) / double(n_ours + n_ref), double(both) / double(n_ref)};
}

}  // namespace devox_test
