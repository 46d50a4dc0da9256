#include "stages/devoxelise/label_selection.hpp"

#include <set>
#include <variant>

#include "formats/error.hpp"

namespace endoproto {

namespace {

// 0/1 mask of `v == value`; the count of voxels set.
std::int64_t select_value(const Volume& v, double value, Volume& mask) {
  mask = make_volume(v.geometry, PixelType::UInt8);
  auto& m = mask.as<std::uint8_t>();
  std::int64_t count = 0;
  std::visit(
      [&](const auto& voxels) {
        for (std::size_t n = 0; n < voxels.size(); ++n) {
          const bool in = static_cast<double>(voxels[n]) == value;
          m[n] = in;
          count += in;
        }
      },
      v.voxels);
  return count;
}

}  // namespace

Volume label_mask(const Volume& labels, std::int64_t label, std::string_view where) {
  Volume mask;
  if (select_value(labels, static_cast<double>(label), mask) > 0) return mask;
  std::set<double> present;
  std::visit(
      [&](const auto& voxels) {
        for (const auto x : voxels) {
          if (x != 0) present.insert(static_cast<double>(x));
          if (present.size() > 20) break;
        }
      },
      labels.voxels);
  std::string list;
  for (const double x : present) list += (list.empty() ? "" : " ") + std::to_string(static_cast<long long>(x));
  fail(where, "label", std::to_string(label) + " is absent from the map (labels present: " +
                           (list.empty() ? std::string("none") : list + (present.size() > 20 ? " ..." : "")) + ")");
}

Volume segment_mask(const LabelSegmentation& segmentation, const std::string& name, std::string_view where) {
  const SegmentInfo* found = nullptr;
  std::string names;
  for (const SegmentInfo& s : segmentation.segments) {
    names += (names.empty() ? "'" : ", '") + s.name + "'";
    if (s.name != name) continue;
    if (found) fail(where, "segment", "'" + name + "' names two segments (" + found->id + " and " + s.id + ")");
    found = &s;
  }
  if (!found) fail(where, "segment", "no segment named '" + name + "' (segments: " + names + ")");
  Volume mask;
  if (select_value(segmentation.layers[static_cast<std::size_t>(found->layer)], static_cast<double>(found->label_value),
                   mask) == 0)
    fail(where, "segment", "'" + name + "' has no voxel (label value " + std::to_string(found->label_value) + " in layer " +
                               std::to_string(found->layer) + ")");
  return mask;
}

}  // namespace endoproto
