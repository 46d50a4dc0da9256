// Lists of points read from files, in the project frame (LPS, mm): seeds, sources and targets
// placed in another tool. The encoding is chosen from the extension:
//   .mrk.json  3D Slicer markups (schema markups-schema-v1.0.x): the control points of every
//              markup in the file, in file order (fiducials, curves, lines: all are points);
//              "positionStatus": "undefined" points are skipped. Each markup's
//              "coordinateSystem" is honoured, "LPS" by the schema's default when absent;
//              "coordinateUnits" "mm" (the default) or "um".
//   .csv       x,y,z in mm, one point a line, separated by commas (or semicolons, or tabs).
//              Without a header row each line is exactly x,y,z, in LPS (the project frame).
//              A header row (its first field not a number) names the columns: "x,y,z" or
//              "l,p,s" (LPS), or "r,a,s" (RAS, converted); other columns (a label, say) are
//              ignored. Lines starting with '#' and blank lines are skipped.
//   .fcsv      3D Slicer's legacy fiducial list: "# CoordinateSystem = RAS|LPS|0|1" (0 = RAS,
//              1 = LPS; RAS when absent, as Slicer 4 wrote it), "# columns = id,x,y,z,...".
// Every coordinate must be a finite number; at most kMaxPointsInFile points. Throws
// FormatError(file, field, what) naming the markup, control point, line or column at fault.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

#include "formats/limits.hpp"

namespace endoproto {

// More points than any seed or target list needs, few enough to hold in memory from a header.
constexpr std::int64_t kMaxPointsInFile = 1'000'000;

// True when the name ends with .mrk.json, .csv or .fcsv (any letter case).
bool is_points_file(std::string_view path);

// The points of the file, LPS mm, in file order. At least one point, or FormatError.
std::vector<Eigen::Vector3d> read_points(const std::filesystem::path& path,
                                         const ReadLimits& limits = default_limits());

}  // namespace endoproto
