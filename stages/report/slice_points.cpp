#include "stages/report/slice_points.hpp"

#include "formats/points_io.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace endoproto::report {

namespace {

std::string trim(std::string s) {
  const auto a = s.find_first_not_of(" \t");
  if (a == std::string::npos) return {};
  const auto b = s.find_last_not_of(" \t");
  return s.substr(a, b - a + 1);
}

bool parse_number(const std::string& text, double& v) {
  std::size_t used = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size() && std::isfinite(v);
}

// The point at fraction f of the arc from the source to the farthest end, on that path.
Eigen::Vector3d point_at_arc_fraction(const Centreline& c, double f) {
  int far_branch = -1;
  double far_arc = -1.0;
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const auto& pts = c.branches[b].points;
    if (!pts.empty() && pts.back().arc_mm > far_arc) {
      far_arc = pts.back().arc_mm;
      far_branch = static_cast<int>(b);
    }
  }
  // The path: the farthest branch and the branches ending where it starts, back to the source.
  std::vector<int> path{far_branch};
  for (std::size_t guard = 0; guard < c.branches.size(); ++guard) {
    const int start = c.branches[path.back()].start_node;
    int parent = -1;
    for (std::size_t b = 0; b < c.branches.size(); ++b)
      if (c.branches[b].end_node == start && start >= 0 && static_cast<int>(b) != path.back()) parent = static_cast<int>(b);
    if (parent < 0) break;
    path.push_back(parent);
  }
  const double want = f * far_arc;
  Eigen::Vector3d best = c.branches[far_branch].points.front().position_mm;
  double best_gap = INFINITY;
  for (int b : path)
    for (const auto& p : c.branches[b].points)
      if (std::abs(p.arc_mm - want) < best_gap) {
        best_gap = std::abs(p.arc_mm - want);
        best = p.position_mm;
      }
  return best;
}

}  // namespace

std::vector<NamedPoint> resolve_points(std::string_view list, const Centreline* centreline,
                                       std::string_view option) {
  const std::string opt(option);
  std::vector<NamedPoint> out;
  std::stringstream ss{std::string(list)};
  std::string item;
  auto need_centreline = [&](const std::string& what) {
    if (centreline == nullptr || centreline->branches.empty())
      throw std::invalid_argument(opt + ": '" + what + "' needs a centreline (--centreline)");
  };
  while (std::getline(ss, item, ';')) {
    item = trim(item);
    if (item.empty()) continue;
    if (item == "source") {
      need_centreline(item);
      const int s = centreline->source_node();
      if (s < 0) throw std::invalid_argument(opt + ": 'source': the centreline has no Source node");
      out.push_back({item, centreline->nodes[s].position_mm});
    } else if (item == "bifurcations") {
      need_centreline(item);
      for (const auto& n : centreline->nodes)
        if (n.kind == NodeKind::Bifurcation) out.push_back({item, n.position_mm});
    } else if (is_points_file(item)) {
      const std::vector<Eigen::Vector3d> points = read_points(item);
      for (std::size_t k = 0; k < points.size(); ++k) out.push_back({item + "[" + std::to_string(k) + "]", points[k]});
    } else if (item.rfind("arc:", 0) == 0) {
      need_centreline(item);
      double f = 0.0;
      if (!parse_number(item.substr(4), f) || f < 0.0 || f > 1.0)
        throw std::invalid_argument(opt + ": '" + item + "': expected arc:F with F in 0..1");
      out.push_back({item, point_at_arc_fraction(*centreline, f)});
    } else {
      std::stringstream xs(item);
      std::string part;
      std::vector<double> v;
      while (std::getline(xs, part, ',')) {
        double x = 0.0;
        if (!parse_number(trim(part), x))
          throw std::invalid_argument(opt + ": '" + item + "': expected X,Y,Z (mm), source, bifurcations or arc:F");
        v.push_back(x);
      }
      if (v.size() != 3)
        throw std::invalid_argument(opt + ": '" + item + "': expected X,Y,Z (mm), source, bifurcations or arc:F");
      out.push_back({item, Eigen::Vector3d(v[0], v[1], v[2])});
    }
  }
  return out;
}

}  // namespace endoproto::report
