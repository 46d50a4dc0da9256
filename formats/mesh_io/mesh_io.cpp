#include "formats/mesh_io/mesh_io.hpp"

#include <cctype>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_formats.hpp"

namespace endoproto {

namespace mesh_formats {

std::optional<Frame> find_space_tag(std::string_view text) {
  constexpr std::string_view key = "SPACE=";
  for (std::size_t p = text.find(key); p != std::string_view::npos; p = text.find(key, p + 1)) {
    const std::string_view name = text.substr(p + key.size(), 3);
    if (const auto f = parse_frame(name)) {
      // "SPACE=RASX" is not a tag.
      const std::size_t after = p + key.size() + 3;
      if (after >= text.size() || !std::isalnum(static_cast<unsigned char>(text[after]))) return f;
    }
  }
  return std::nullopt;
}

}  // namespace mesh_formats

namespace {

enum class MeshFormat { Stl, Ply, Obj, Vtp, Vtk, Unknown };

MeshFormat format_of(const std::filesystem::path& path) {
  const std::string ext = file_extension(path);
  if (ext == ".stl") return MeshFormat::Stl;
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".vtp") return MeshFormat::Vtp;
  if (ext == ".vtk") return MeshFormat::Vtk;
  return MeshFormat::Unknown;
}

[[noreturn]] void unknown_extension(const std::filesystem::path& path) {
  std::string what = "\"";
  what += file_extension(path);
  what += "\" is not a mesh format (.stl .ply .obj .vtp .vtk)";
  fail(path.string(), "extension", what);
}

}  // namespace

SurfaceMesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options) {
  mesh_formats::TaggedMesh t;
  switch (format_of(path)) {
    case MeshFormat::Stl: t = mesh_formats::read_stl(path, options.limits); break;
    case MeshFormat::Ply: t = mesh_formats::read_ply(path, options.limits); break;
    case MeshFormat::Obj: t = mesh_formats::read_obj(path, options.limits); break;
    case MeshFormat::Vtp: t = mesh_formats::read_vtp_mesh(path, options.limits); break;
    case MeshFormat::Vtk: t = mesh_formats::read_vtk_legacy(path, options.limits); break;
    case MeshFormat::Unknown: unknown_extension(path);
  }
  const Frame frame = t.tag.value_or(options.file_frame);
  convert_mesh_frame(t.mesh, frame != Frame::LPS);
  validate_mesh(t.mesh, path.string());
  return std::move(t.mesh);
}

void write_mesh(const std::filesystem::path& path, const SurfaceMesh& mesh, const MeshWriteOptions& options) {
  const MeshFormat format = format_of(path);
  if (format == MeshFormat::Unknown) unknown_extension(path);
  validate_mesh(mesh, path.string());
  SurfaceMesh out = mesh;
  convert_mesh_frame(out, options.file_frame != Frame::LPS);
  switch (format) {
    case MeshFormat::Stl: mesh_formats::write_stl(path, out, options.file_frame, options.binary); break;
    case MeshFormat::Ply: mesh_formats::write_ply(path, out, options.file_frame, options.binary); break;
    case MeshFormat::Obj: mesh_formats::write_obj(path, out, options.file_frame); break;
    case MeshFormat::Vtp: mesh_formats::write_vtp_mesh(path, out, options.file_frame, options.binary); break;
    case MeshFormat::Vtk: mesh_formats::write_vtk_legacy(path, out, options.file_frame, options.binary); break;
    case MeshFormat::Unknown: break;
  }
}

bool is_mesh_path(const std::filesystem::path& path) { return format_of(path) != MeshFormat::Unknown; }

}  // namespace endoproto
