// A format-neutral image of a VTK PolyData file: points, polygon and line cells, and named
// point/cell arrays. formats/mesh_io and formats/centreline_io build on it; nothing else should.
//
// Coordinates are as stored in the file: the frame conversion is the caller's. Frame tags travel
// as the FieldData string array "SPACE" holding "RAS" or "LPS" (field_strings["SPACE"]), the
// .vtp form of the Slicer-style "SPACE=RAS" tag; readers of ours look there.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "formats/limits.hpp"

namespace endoproto::vtk {

struct DataArray {
  int components = 1;
  std::vector<double> values;  // tuples * components, row-major
  // VTK element type: as read from the file ("Float32", "Int32", "UInt8", ...). When writing, an
  // integer type is used if every value is an integer within its range; anything else (and an
  // empty type) is written as Float64, so values round-trip exactly.
  std::string type;
  std::size_t tuples() const { return components > 0 ? values.size() / components : 0; }
};

struct PolyData {
  std::vector<Eigen::Vector3d> points;
  // Cells as connectivity lists (each cell a list of point indices).
  std::vector<std::vector<std::int64_t>> polys;
  std::vector<std::vector<std::int64_t>> lines;
  std::map<std::string, DataArray> point_data;
  // One tuple per cell in the order of `lines`, then of `polys`. This is VTK's own cell order
  // (verts, lines, strips, polys) for files without verts and strips; when reading others, the
  // tuples of vertex cells are dropped with the cells, and a strip's tuple is repeated for each
  // of its triangles, so the arrays stay aligned with `lines` and `polys`.
  std::map<std::string, DataArray> cell_data;
  std::map<std::string, DataArray> field_data;
  // FieldData string arrays (vtkStringArray), e.g. "SPACE" -> {"RAS"}. String arrays of point
  // and cell data are skipped when reading.
  std::map<std::string, std::vector<std::string>> field_strings;
  // Name of the point array that PointData designates as the normals (its Normals="..."
  // attribute); empty if none. The writer sets the attribute when the named array exists.
  std::string point_normals;
};

// Reads a VTK XML PolyData file (.vtp): ascii, binary (base64) and appended (raw or base64) data,
// UInt32 or UInt64 headers, vtkZLibDataCompressor, both byte orders; all numeric element types.
// Triangle strips are converted to triangles and appended to polys; vertex cells are dropped.
// Several Pieces are concatenated (indices shifted). Validates every index and every size
// against `limits` and the bytes present before allocating; throws FormatError naming the file
// and the field.
PolyData read_vtp(const std::filesystem::path& path, const ReadLimits& limits = default_limits());

struct VtpWriteOptions {
  enum class Encoding {
    Ascii,       // format="ascii"
    Base64,      // format="binary", uncompressed
    Base64Zlib,  // format="binary", vtkZLibDataCompressor (VTK's own default form)
  };
  Encoding encoding = Encoding::Base64Zlib;
  bool header_uint64 = true;  // header_type UInt64 (no 4 GiB limit per array), else UInt32
};

// Writes a VTK XML PolyData file, binary base64 with zlib compression when `compress` (the form
// VTK itself writes by default), else ascii. Points are Float64, connectivity and offsets Int64,
// little endian. Atomic (temporary, then rename). Throws FormatError naming the file when the
// data is inconsistent (index out of range, array sizes not matching their points or cells).
void write_vtp(const std::filesystem::path& path, const PolyData& data, bool compress = true);
void write_vtp(const std::filesystem::path& path, const PolyData& data, const VtpWriteOptions& options);

}  // namespace endoproto::vtk
