#include "stages/common/points_arg.hpp"

#include <sstream>

#include "formats/error.hpp"
#include "formats/points_io.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/common/triple.hpp"

namespace endoproto::cli {

std::vector<Eigen::Vector3d> parse_points(std::string_view option, const std::string& text) {
  if (is_points_file(text)) return read_points(text);
  std::vector<Eigen::Vector3d> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ';');) {
    if (item.find_first_not_of(" \t") == std::string::npos) continue;
    const auto p = parse_triple<double>(option, item, expected_triple("X,Y,Z in mm"));
    out.emplace_back(p[0], p[1], p[2]);
  }
  if (out.empty()) throw UsageError(std::string(option) + ": no point given");
  return out;
}

Eigen::Vector3d parse_point(std::string_view option, const std::string& text) {
  const auto points = parse_points(option, text);
  if (points.size() == 1) return points.front();
  if (is_points_file(text)) fail(text, option, "holds " + std::to_string(points.size()) + " points, the option takes one");
  throw UsageError(std::string(option) + ": expected one point, got " + std::to_string(points.size()));
}

}  // namespace endoproto::cli
