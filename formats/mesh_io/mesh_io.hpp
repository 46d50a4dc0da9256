// Reading and writing SurfaceMesh files, by extension: .stl (binary or ascii), .ply (ascii,
// binary little/big endian), .obj, .vtp (VTK XML PolyData).
//
// Frames: mesh files carry no reliable frame tag, so the caller says which frame the file is in
// (VMTK, 3D Slicer models since 4.11 excepted, and most vascular tools write RAS; endoproto writes
// LPS unless asked otherwise). Where a file carries a Slicer-style "SPACE=RAS"/"SPACE=LPS" tag
// (STL header, PLY/OBJ comment, our .vtp field data "SPACE"), the tag wins over the option.
#pragma once

#include <filesystem>
#include <optional>

#include "formats/frame.hpp"
#include "formats/limits.hpp"
#include "formats/mesh.hpp"

namespace endoproto {

struct MeshReadOptions {
  Frame file_frame = Frame::LPS;  // frame of the file's coordinates when it carries no tag
  ReadLimits limits = default_limits();
};

struct MeshWriteOptions {
  Frame file_frame = Frame::LPS;  // frame to write the coordinates in; recorded as a tag
  bool binary = true;             // STL/PLY binary, VTP zlib-compressed; false: ascii
};

SurfaceMesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options = {});
void write_mesh(const std::filesystem::path& path, const SurfaceMesh& mesh,
                const MeshWriteOptions& options = {});
bool is_mesh_path(const std::filesystem::path& path);

}  // namespace endoproto
