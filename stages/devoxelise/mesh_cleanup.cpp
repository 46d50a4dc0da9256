#include "stages/devoxelise/mesh_cleanup.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Surface_mesh.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace endoproto {

namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;
}  // namespace

MeshCleanupReport cleanup_mesh(SurfaceMesh& in, const MeshCleanupOptions& options) {
  MeshCleanupReport report;
  report.faces_before = static_cast<std::int64_t>(in.faces.size());
  Mesh mesh;
  std::vector<Mesh::Vertex_index> vid;
  vid.reserve(in.vertices.size());
  for (const auto& v : in.vertices) vid.push_back(mesh.add_vertex(Point(v.x(), v.y(), v.z())));
  auto label = mesh.add_property_map<Mesh::Face_index, std::int32_t>("f:label", 0).first;
  for (size_t f = 0; f < in.faces.size(); ++f) {
    const auto& t = in.faces[f];
    const Mesh::Face_index fi = mesh.add_face(vid[static_cast<size_t>(t[0])], vid[static_cast<size_t>(t[1])],
                                              vid[static_cast<size_t>(t[2])]);
    if (fi == Mesh::null_face())
      throw std::runtime_error("mesh clean-up: face " + std::to_string(f) + " breaks 2-manifoldness");
    label[fi] = in.face_labels.empty() ? 0 : in.face_labels[f];
  }

  if (options.remove_degenerate) PMP::remove_degenerate_faces(mesh);
  if (options.orient_outward && CGAL::is_closed(mesh) && !PMP::is_outward_oriented(mesh)) {
    PMP::reverse_face_orientations(mesh);
    report.reoriented = true;
  }
  if (options.remesh_edge_mm > 0.0) {
    auto constrained = mesh.add_property_map<Mesh::Edge_index, bool>("e:constrained", false).first;
    for (const auto e : mesh.edges()) {
      const auto h = mesh.halfedge(e);
      const auto f0 = mesh.face(h), f1 = mesh.face(mesh.opposite(h));
      if (f0 != Mesh::null_face() && f1 != Mesh::null_face() && label[f0] != label[f1]) constrained[e] = true;
    }
    PMP::isotropic_remeshing(faces(mesh), options.remesh_edge_mm, mesh,
                             CGAL::parameters::number_of_iterations(options.remesh_iterations)
                                 .edge_is_constrained_map(constrained)
                                 .face_patch_map(label));
    report.remeshed = true;
  }
  mesh.collect_garbage();

  SurfaceMesh out;
  out.vertices.reserve(mesh.number_of_vertices());
  std::vector<std::int32_t> index(mesh.number_of_vertices(), -1);
  for (const auto v : mesh.vertices()) {
    index[v.idx()] = static_cast<std::int32_t>(out.vertices.size());
    const Point& p = mesh.point(v);
    out.vertices.emplace_back(p.x(), p.y(), p.z());
  }
  for (const auto f : mesh.faces()) {
    std::array<std::int32_t, 3> t{};
    int k = 0;
    for (const auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) t[static_cast<size_t>(k)] = index[v.idx()];
      ++k;
    }
    if (k != 3) throw std::runtime_error("mesh clean-up: a face is not a triangle");
    out.faces.push_back(t);
    out.face_labels.push_back(label[f]);
  }
  report.faces_after = static_cast<std::int64_t>(out.faces.size());
  in = std::move(out);
  return report;
}

}  // namespace endoproto
