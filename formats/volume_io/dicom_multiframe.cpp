#include "formats/volume_io/dicom_multiframe.hpp"

#include <gdcmTag.h>

#include <optional>
#include <string>

#include "formats/error.hpp"
#include "formats/volume_io/dicom_values.hpp"

namespace endoproto::dicom {

namespace {

const gdcm::Tag kSharedGroups(0x5200, 0x9229);
const gdcm::Tag kPerFrameGroups(0x5200, 0x9230);

struct Group {
  gdcm::Tag tag;
  const char* name;
};
const Group kPlanePosition{gdcm::Tag(0x0020, 0x9113), "PlanePositionSequence"};
const Group kPlaneOrientation{gdcm::Tag(0x0020, 0x9116), "PlaneOrientationSequence"};
const Group kPixelMeasures{gdcm::Tag(0x0028, 0x9110), "PixelMeasuresSequence"};
const Group kPixelValueTransformation{gdcm::Tag(0x0028, 0x9145), "PixelValueTransformationSequence"};

// A functional group of one frame: its own item's, else the shared one. `prefix` names where it
// was found, for messages about its attributes.
struct FoundGroup {
  gdcm::DataSet ds;
  std::string prefix;
};

std::optional<FoundGroup> find_group(const gdcm::DataSet& frame, const std::optional<gdcm::DataSet>& shared,
                                     const Group& group, unsigned index) {
  if (auto g = sequence_item(frame, group.tag))
    return FoundGroup{std::move(*g), "PerFrameFunctionalGroupsSequence[" + std::to_string(index) + "]." +
                                         group.name + "."};
  if (shared)
    if (auto g = sequence_item(*shared, group.tag))
      return FoundGroup{std::move(*g), std::string("SharedFunctionalGroupsSequence.") + group.name + "."};
  return std::nullopt;
}

[[noreturn]] void missing(const std::string& where, const Group& group, unsigned index, const char* attribute) {
  fail(where, group.name,
       "frame " + std::to_string(index + 1) + ": " + attribute +
           " missing from its per-frame and the shared functional groups: the frame cannot be placed");
}

}  // namespace

bool is_multiframe(const gdcm::DataSet& ds, const PixelFormat& format) {
  return format.frames > 1 || ds.FindDataElement(kPerFrameGroups) || ds.FindDataElement(kSharedGroups);
}

std::vector<Plane> multiframe_planes(const gdcm::DataSet& ds, const std::filesystem::path& path,
                                     const PixelFormat& format) {
  const std::string where = path.string();
  const std::vector<gdcm::DataSet> frames = sequence_items(ds, kPerFrameGroups);
  if (frames.empty())
    fail(where, "PerFrameFunctionalGroupsSequence",
         "missing: a multi-frame image of " + std::to_string(format.frames) +
             " frames without its functional groups has no geometry (each frame's position, orientation and "
             "pixel spacing)");
  if (frames.size() != format.frames)
    fail(where, "PerFrameFunctionalGroupsSequence",
         std::to_string(frames.size()) + " items for " + std::to_string(format.frames) + " frames (NumberOfFrames)");
  const std::optional<gdcm::DataSet> shared = sequence_item(ds, kSharedGroups);
  Plane top_level;  // the legacy top-level rescale, used where no frame has its own
  read_rescale(ds, where, "", top_level);

  std::vector<Plane> planes;
  planes.reserve(frames.size());
  for (unsigned n = 0; n < frames.size(); ++n) {
    Plane p;
    p.path = path;
    p.name = "frame " + std::to_string(n + 1);
    p.frame = n;
    p.format = format;
    const auto position = find_group(frames[n], shared, kPlanePosition, n);
    if (!position || !read_position(position->ds, where, position->prefix, p))
      missing(where, kPlanePosition, n, "ImagePositionPatient");
    const auto orientation = find_group(frames[n], shared, kPlaneOrientation, n);
    if (!orientation || !read_orientation(orientation->ds, where, orientation->prefix, p))
      missing(where, kPlaneOrientation, n, "ImageOrientationPatient");
    const auto measures = find_group(frames[n], shared, kPixelMeasures, n);
    if (!measures || !read_pixel_spacing(measures->ds, where, measures->prefix, p))
      missing(where, kPixelMeasures, n, "PixelSpacing");
    p.slope = top_level.slope;
    p.intercept = top_level.intercept;
    if (const auto rescale = find_group(frames[n], shared, kPixelValueTransformation, n))
      read_rescale(rescale->ds, where, rescale->prefix, p);
    planes.push_back(std::move(p));
  }
  return planes;
}

}  // namespace endoproto::dicom
