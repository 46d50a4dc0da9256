// Shared reading of 3D Slicer markups JSON (.mrk.json, schema markups-schema-v1.0.x), for the
// centreline and points readers. Internal to formats/.
#pragma once

#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>

#include "formats/frame.hpp"

namespace endoproto {

// The file's "markups" array, after the depth check and the parse. FormatError(where, "JSON" or
// "markups") otherwise.
nlohmann::json parse_markups(const std::string& bytes, const std::string& where);

// How one markup's control points are placed: "coordinateSystem" (LPS by the schema's default,
// or RAS) and "coordinateUnits" ("mm", the default, or "um") as a factor to mm. `path` names the
// markup in errors ("markups[2]").
struct MarkupPlacement {
  Frame frame = Frame::LPS;
  double to_mm = 1.0;
};
MarkupPlacement markup_placement(const nlohmann::json& markup, const std::string& where, const std::string& path);

// A control point's position in the file's frame and unit, or nullopt when its positionStatus is
// "undefined" (Slicer's placeholder). FormatError(where, path or path + ".position") when it is
// not an object or its position not 3 numbers.
std::optional<Eigen::Vector3d> control_point_position(const nlohmann::json& cp, const std::string& where,
                                                      const std::string& path);

}  // namespace endoproto
