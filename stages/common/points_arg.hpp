// Points given on the command line (LPS mm, the project frame), typed or from a file:
//   "X,Y,Z"                  one point
//   "X,Y,Z;X,Y,Z;..."        several
//   PATH.mrk.json|.csv|.fcsv every point of a 3D Slicer markups, CSV or fiducial file, read by
//                            formats/points_io.hpp (its frame honoured, converted to LPS)
// A malformed typed value is a usage error (cli::UsageError, exit 2, naming the option); a file
// that cannot be read or holds no valid point is a failure of the run (FormatError naming the
// file and field, exit 1).
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

namespace endoproto::cli {

// Help texts of a one-point and a several-points option: what they accept, units and frame.
inline constexpr const char* kPointForms = "X,Y,Z (LPS mm) or a .mrk.json/.csv/.fcsv file of one point";
inline constexpr const char* kPointsForms = "X,Y,Z;X,Y,Z;... (LPS mm) or a .mrk.json/.csv/.fcsv file";

// Every point `text` gives for `option` (see above): at least one.
std::vector<Eigen::Vector3d> parse_points(std::string_view option, const std::string& text);

// Exactly one point: several typed points are a usage error, a file of several a FormatError
// naming the file, the option and the count.
Eigen::Vector3d parse_point(std::string_view option, const std::string& text);

}  // namespace endoproto::cli
