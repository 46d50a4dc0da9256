// Reading and writing SurfaceMesh files, by extension: .stl (binary or ascii), .ply (ascii,
// binary little/big endian), .obj, .vtp (VTK XML PolyData), .vtk (legacy VTK POLYDATA, ascii or
// binary).
//
// Frames: mesh files carry no reliable frame tag, so the caller says which frame the file is in
// (VMTK, 3D Slicer models since 4.11 excepted, and most vascular tools write RAS; endoproto writes
// LPS unless asked otherwise). Where a file carries a Slicer-style "SPACE=RAS"/"SPACE=LPS" tag
// (STL header text or ascii "solid" line, PLY "comment SPACE=RAS", OBJ "# SPACE=RAS", .vtp
// FieldData string array "SPACE" holding "RAS" or "LPS", legacy .vtk title line), the tag wins over the option. Every
// writer records the tag in that form.
//
// What each format keeps: STL positions only (binary as float32; corners at exactly equal
// positions are welded into shared vertices when reading); PLY positions and normals as double,
// face labels as face property "label"; OBJ positions and normals (kept when reading only if
// they map one to one onto vertices); VTP everything (normals as the point array "Normals",
// labels as cell data "FaceLabel", face groups from "ModelFaceID" or "CellEntityIds"); legacy VTK
// the same (positions and normals written as double, labels and groups as int cell scalars).
// Polygons are fan-triangulated, VTP and VTK triangle strips split.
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
  bool binary = true;             // STL/PLY binary, VTP zlib-compressed; false: ascii (OBJ
                                  // is always ascii). Ascii numbers round-trip doubles exactly.
};

SurfaceMesh read_mesh(const std::filesystem::path& path, const MeshReadOptions& options = {});
void write_mesh(const std::filesystem::path& path, const SurfaceMesh& mesh,
                const MeshWriteOptions& options = {});
bool is_mesh_path(const std::filesystem::path& path);

}  // namespace endoproto
