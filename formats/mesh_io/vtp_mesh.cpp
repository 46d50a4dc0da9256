// SurfaceMesh as VTK XML PolyData: polygons (fan-triangulated; strips arrive as triangles from
// read_vtp), point normals, cell data "FaceLabel", and the frame tag as the FieldData string
// array "SPACE".
#include <cmath>
#include <limits>

#include "formats/error.hpp"
#include "formats/mesh_io/mesh_formats.hpp"
#include "formats/vtk/polydata.hpp"

namespace endoproto::mesh_formats {

TaggedMesh read_vtp_mesh(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const vtk::PolyData pd = vtk::read_vtp(path, limits);
  TaggedMesh t;
  if (const auto it = pd.field_strings.find("SPACE"); it != pd.field_strings.end() && !it->second.empty()) {
    t.tag = parse_frame(it->second.front());
    if (!t.tag) fail(where, "FieldData SPACE", "\"" + it->second.front() + "\" is neither RAS nor LPS");
  }
  if (pd.points.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    fail(where, "Points", "too many points for 32-bit indices");
  t.mesh.vertices = pd.points;

  const vtk::DataArray* labels = nullptr;
  if (const auto it = pd.cell_data.find("FaceLabel"); it != pd.cell_data.end()) {
    if (it->second.components != 1)
      fail(where, "CellData FaceLabel", std::to_string(it->second.components) + " components, expected 1");
    labels = &it->second;
  }
  // The source model's face ids, VMTK's or SimVascular's name.
  const vtk::DataArray* groups = nullptr;
  std::string groups_name;
  for (const char* name : {"CellEntityIds", "ModelFaceID"})
    if (const auto it = pd.cell_data.find(name); !groups && it != pd.cell_data.end() && it->second.components == 1) {
      groups = &it->second;
      groups_name = std::string("CellData ") + name;
    }
  for (std::size_t i = 0; i < pd.polys.size(); ++i) {
    const auto& cell = pd.polys[i];
    if (cell.size() < 3) fail(where, "Polys", "cell " + std::to_string(i) + " has " + std::to_string(cell.size()) + " points");
    auto int32_of = [&](const vtk::DataArray& a, const std::string& field) {
      const double v = a.values[pd.lines.size() + i];
      if (!(v >= std::numeric_limits<std::int32_t>::min() && v <= std::numeric_limits<std::int32_t>::max()) ||
          v != std::floor(v))
        fail(where, field, "value " + std::to_string(v) + " of cell " + std::to_string(i) + " is not an Int32");
      return static_cast<std::int32_t>(v);
    };
    const std::int32_t label = labels ? int32_of(*labels, "CellData FaceLabel") : 0;
    const std::int32_t group = groups ? int32_of(*groups, groups_name) : 0;
    for (std::size_t k = 1; k + 1 < cell.size(); ++k) {
      t.mesh.faces.push_back({static_cast<std::int32_t>(cell[0]), static_cast<std::int32_t>(cell[k]),
                              static_cast<std::int32_t>(cell[k + 1])});
      if (labels) t.mesh.face_labels.push_back(label);
      if (groups) t.mesh.face_groups.push_back(group);
    }
  }
  const std::string normals_name = pd.point_normals.empty() ? "Normals" : pd.point_normals;
  if (const auto it = pd.point_data.find(normals_name);
      it != pd.point_data.end() && it->second.components == 3 && it->second.tuples() == pd.points.size()) {
    const auto& v = it->second.values;
    t.mesh.vertex_normals.resize(pd.points.size());
    for (std::size_t i = 0; i < pd.points.size(); ++i) t.mesh.vertex_normals[i] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
  }
  return t;
}

void write_vtp_mesh(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame, bool binary) {
  vtk::PolyData pd;
  pd.points = mesh.vertices;
  pd.polys.reserve(mesh.faces.size());
  for (const auto& f : mesh.faces) pd.polys.push_back({f[0], f[1], f[2]});
  if (!mesh.vertex_normals.empty()) {
    vtk::DataArray& n = pd.point_data["Normals"];
    n.components = 3;
    n.type = "Float64";
    n.values.reserve(mesh.vertex_normals.size() * 3);
    for (const auto& v : mesh.vertex_normals) n.values.insert(n.values.end(), {v.x(), v.y(), v.z()});
    pd.point_normals = "Normals";
  }
  if (!mesh.face_labels.empty()) {
    vtk::DataArray& l = pd.cell_data["FaceLabel"];
    l.type = "Int32";
    l.values.assign(mesh.face_labels.begin(), mesh.face_labels.end());
  }
  pd.field_strings["SPACE"] = {frame_name(frame)};
  vtk::VtpWriteOptions o;
  o.encoding = binary ? vtk::VtpWriteOptions::Encoding::Base64Zlib : vtk::VtpWriteOptions::Encoding::Ascii;
  vtk::write_vtp(path, pd, o);
}

}  // namespace endoproto::mesh_formats
