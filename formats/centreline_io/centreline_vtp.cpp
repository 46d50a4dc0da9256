// Centreline as VTK XML PolyData (.vtp), the VMTK form: each line cell is one branch.
//
// Point arrays: MaximumInscribedSphereRadius (VMTK's name; "Radius" is accepted when it is
// absent; with neither, radii are 0 so that a bare polyline still reads), Abscissas (arc, mm) and
// FrenetTangent (3 components). Our graph travels as cell data BranchStartNode / BranchEndNode
// and field data NodeKinds (0 Source, 1 Bifurcation, 2 End) / NodePositions (3 components); when
// all four are present the graph, arcs and tangents are restored as stored, otherwise (VMTK files,
// or files passed through tools that drop field data) nodes, arcs and tangents are rebuilt with
// build_nodes. The frame is the field string array "SPACE" when present (the tag formats/vtk
// defines for meshes too), else options.file_frame.
#include <cmath>
#include <string>

#include "formats/centreline_io/centreline_codecs.hpp"
#include "formats/error.hpp"
#include "formats/vtk/polydata.hpp"

namespace endoproto::centreline_codec {

namespace {

constexpr const char* kRadius = "MaximumInscribedSphereRadius";
constexpr const char* kRadiusAlt = "Radius";
constexpr const char* kArc = "Abscissas";
constexpr const char* kTangent = "FrenetTangent";
constexpr const char* kStartNode = "BranchStartNode";
constexpr const char* kEndNode = "BranchEndNode";
constexpr const char* kNodeKinds = "NodeKinds";
constexpr const char* kNodePositions = "NodePositions";
constexpr const char* kSpace = "SPACE";

// The named array if present, after checking its shape; nullptr if absent.
const vtk::DataArray* find_array(const std::map<std::string, vtk::DataArray>& arrays, const char* name,
                                 int components, std::size_t tuples, const std::string& where) {
  const auto it = arrays.find(name);
  if (it == arrays.end()) return nullptr;
  const auto& a = it->second;
  if (a.components != components || a.values.size() != tuples * static_cast<std::size_t>(components))
    fail(where, name,
         "expected " + std::to_string(tuples) + " tuples of " + std::to_string(components) + " components, got " +
             std::to_string(a.values.size()) + " values of " + std::to_string(a.components) + " components");
  return &a;
}

// A stored node index or kind: an integer in [0, bound).
int small_index(double v, std::size_t bound, const std::string& where, const std::string& field) {
  if (!(v >= 0.0 && v < static_cast<double>(bound)) || v != std::floor(v))
    fail(where, field, "value " + format_double(v) + " out of range [0, " + std::to_string(bound) + ")");
  return static_cast<int>(v);
}

}  // namespace

Centreline read_vtp(const std::filesystem::path& path, const CentrelineReadOptions& options) {
  const std::string where = path.string();
  const vtk::PolyData pd = vtk::read_vtp(path, options.limits);
  if (pd.lines.empty()) fail(where, "Lines", "no line cells: the file holds no centreline");

  Frame frame = options.file_frame;
  if (const auto it = pd.field_strings.find(kSpace); it != pd.field_strings.end()) {
    const auto f = it->second.empty() ? std::nullopt : parse_frame(it->second.front());
    if (!f) fail(where, kSpace, "expected \"LPS\" or \"RAS\"");
    frame = *f;
  }

  const std::size_t np = pd.points.size();
  const vtk::DataArray* radius = find_array(pd.point_data, kRadius, 1, np, where);
  if (!radius) radius = find_array(pd.point_data, kRadiusAlt, 1, np, where);

  // Line cells are first in VTK's cell order (no verts or strips survive reading).
  const std::size_t ncells = pd.lines.size() + pd.polys.size();
  const vtk::DataArray* start = find_array(pd.cell_data, kStartNode, 1, ncells, where);
  const vtk::DataArray* end = find_array(pd.cell_data, kEndNode, 1, ncells, where);
  const vtk::DataArray* kinds = nullptr;
  const vtk::DataArray* node_pos = nullptr;
  if (const auto it = pd.field_data.find(kNodeKinds); it != pd.field_data.end()) {
    kinds = &it->second;
    if (kinds->components != 1) fail(where, kNodeKinds, "expected 1 component");
    node_pos = find_array(pd.field_data, kNodePositions, 3, kinds->tuples(), where);
  }
  const bool ours = start && end && kinds && node_pos;

  Centreline c;
  c.branches.resize(pd.lines.size());
  std::int64_t total = 0;
  for (std::size_t b = 0; b < pd.lines.size(); ++b) {
    const auto& cell = pd.lines[b];
    const std::string field = "Lines[" + std::to_string(b) + "]";
    total += static_cast<std::int64_t>(cell.size());
    if (total > options.limits.max_elements)
      fail(where, field, "the point count exceeds the limit of " + std::to_string(options.limits.max_elements));
    if (cell.size() < 2) fail(where, field, std::to_string(cell.size()) + " points, a branch needs at least 2");
    auto& pts = c.branches[b].points;
    pts.resize(cell.size());
    for (std::size_t i = 0; i < cell.size(); ++i) {
      const std::int64_t id = cell[i];
      if (id < 0 || static_cast<std::size_t>(id) >= np)
        fail(where, field, "point index " + std::to_string(id) + " out of range [0, " + std::to_string(np) + ")");
      pts[i].position_mm = pd.points[id];
      if (radius) pts[i].radius_mm = radius->values[id];
    }
  }

  if (ours) {
    const std::size_t nn = kinds->tuples();
    c.nodes.resize(nn);
    for (std::size_t n = 0; n < nn; ++n) {
      c.nodes[n].kind = static_cast<NodeKind>(
          small_index(kinds->values[n], 3, where, std::string(kNodeKinds) + "[" + std::to_string(n) + "]"));
      c.nodes[n].position_mm = {node_pos->values[3 * n], node_pos->values[3 * n + 1], node_pos->values[3 * n + 2]};
    }
    for (std::size_t b = 0; b < c.branches.size(); ++b) {
      const std::string sfx = "[" + std::to_string(b) + "]";
      c.branches[b].start_node = small_index(start->values[b], nn, where, kStartNode + sfx);
      c.branches[b].end_node = small_index(end->values[b], nn, where, kEndNode + sfx);
    }
    const vtk::DataArray* arc = find_array(pd.point_data, kArc, 1, np, where);
    const vtk::DataArray* tangent = find_array(pd.point_data, kTangent, 3, np, where);
    if (arc && tangent) {
      for (std::size_t b = 0; b < c.branches.size(); ++b)
        for (std::size_t i = 0; i < pd.lines[b].size(); ++i) {
          const auto id = static_cast<std::size_t>(pd.lines[b][i]);
          auto& p = c.branches[b].points[i];
          p.arc_mm = arc->values[id];
          p.tangent = {tangent->values[3 * id], tangent->values[3 * id + 1], tangent->values[3 * id + 2]};
        }
    } else {
      recompute_arc_and_tangents(c);
    }
  } else {
    build_nodes(c);
  }
  convert_centreline_frame(c, frame != Frame::LPS);
  return c;
}

void write_vtp(const std::filesystem::path& path, const Centreline& c, Frame file_frame) {
  vtk::PolyData pd;
  const std::size_t np = c.point_count();
  pd.points.reserve(np);
  auto& radius = pd.point_data[kRadius];
  auto& arc = pd.point_data[kArc];
  auto& tangent = pd.point_data[kTangent];
  radius.type = arc.type = tangent.type = "Float64";
  tangent.components = 3;
  radius.values.reserve(np);
  arc.values.reserve(np);
  tangent.values.reserve(3 * np);
  auto& start = pd.cell_data[kStartNode];
  auto& end = pd.cell_data[kEndNode];
  start.type = end.type = "Int32";
  // Points are repeated at shared nodes, one run per branch, as VMTK writes its centrelines.
  for (const auto& b : c.branches) {
    std::vector<std::int64_t> cell;
    cell.reserve(b.points.size());
    for (const auto& p : b.points) {
      cell.push_back(static_cast<std::int64_t>(pd.points.size()));
      pd.points.push_back(p.position_mm);
      radius.values.push_back(p.radius_mm);
      arc.values.push_back(p.arc_mm);
      tangent.values.insert(tangent.values.end(), {p.tangent.x(), p.tangent.y(), p.tangent.z()});
    }
    pd.lines.push_back(std::move(cell));
    start.values.push_back(b.start_node);
    end.values.push_back(b.end_node);
  }
  auto& kinds = pd.field_data[kNodeKinds];
  auto& node_pos = pd.field_data[kNodePositions];
  kinds.type = "Int32";
  node_pos.type = "Float64";
  node_pos.components = 3;
  for (const auto& n : c.nodes) {
    kinds.values.push_back(static_cast<double>(static_cast<int>(n.kind)));
    node_pos.values.insert(node_pos.values.end(), {n.position_mm.x(), n.position_mm.y(), n.position_mm.z()});
  }
  pd.field_strings[kSpace] = {frame_name(file_frame)};
  vtk::write_vtp(path, pd, /*compress=*/true);
}

}  // namespace endoproto::centreline_codec
