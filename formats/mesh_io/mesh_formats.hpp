// The per-format SurfaceMesh readers and writers behind read_mesh/write_mesh (mesh_io.hpp).
// They work in the file's own coordinates: read_mesh and write_mesh do the frame conversion.
#pragma once

#include <charconv>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "formats/frame.hpp"
#include "formats/limits.hpp"
#include "formats/mesh.hpp"

namespace endoproto::mesh_formats {

// A mesh as stored in a file, with the file's frame tag when it carries one.
struct TaggedMesh {
  SurfaceMesh mesh;
  std::optional<Frame> tag;
};

TaggedMesh read_stl(const std::filesystem::path& path, const ReadLimits& limits);
TaggedMesh read_ply(const std::filesystem::path& path, const ReadLimits& limits);
TaggedMesh read_obj(const std::filesystem::path& path, const ReadLimits& limits);
TaggedMesh read_vtp_mesh(const std::filesystem::path& path, const ReadLimits& limits);
TaggedMesh read_vtk_legacy(const std::filesystem::path& path, const ReadLimits& limits);

// `mesh` is already in `frame`; the writers record `frame` as the file's tag.
void write_stl(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame, bool binary);
void write_ply(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame, bool binary);
void write_obj(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame);
void write_vtp_mesh(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame, bool binary);
void write_vtk_legacy(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame, bool binary);

// The Slicer-style tag "SPACE=RAS" / "SPACE=LPS" anywhere in `text` (case of the frame name
// ignored); nullopt when there is none.
std::optional<Frame> find_space_tag(std::string_view text);

// Shortest decimal form that parses back to the same double: ascii files round-trip exactly.
inline void append_number(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace endoproto::mesh_formats
