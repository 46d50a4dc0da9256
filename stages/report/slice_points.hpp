// The points a case's slices pass through, given as text specifications (LPS, mm):
//   X,Y,Z          a point
//   source         the centreline's Source node
//   bifurcations   every Bifurcation node (none is not an error: the spec is then empty)
//   arc:F          the centreline point at fraction F (0..1) of the arc length from the source to
//                  the farthest end, on that path
//   FILE           every point of a .mrk.json, .csv or .fcsv file (formats/points_io.hpp), each
//                  named FILE[k]; a file that cannot be read throws its FormatError
// A list is several specifications separated by ';'.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "formats/centreline.hpp"

namespace endoproto::report {

struct NamedPoint {
  std::string spec;               // the specification it came from ("arc:0.5")
  Eigen::Vector3d position_mm;    // LPS
};

// Resolves `list` against `centreline` (which may be empty when only X,Y,Z points are given).
// Throws std::invalid_argument naming `option` and the bad item, or a centreline that lacks what
// a keyword needs.
std::vector<NamedPoint> resolve_points(std::string_view list, const Centreline* centreline,
                                       std::string_view option);

}  // namespace endoproto::report
