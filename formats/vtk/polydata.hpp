// A format-neutral image of a VTK PolyData file: points, polygon and line cells, and named
// point/cell arrays. formats/mesh_io and formats/centreline_io build on it; nothing else should.
//
// Coordinates are as stored in the file: the frame conversion is the caller's.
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
  std::size_t tuples() const { return components > 0 ? values.size() / components : 0; }
};

struct PolyData {
  std::vector<Eigen::Vector3d> points;
  // Cells as connectivity lists (each cell a list of point indices).
  std::vector<std::vector<std::int64_t>> polys;
  std::vector<std::vector<std::int64_t>> lines;
  std::map<std::string, DataArray> point_data;
  std::map<std::string, DataArray> cell_data;   // cell order: verts, lines, strips, polys (VTK's)
  std::map<std::string, DataArray> field_data;
};

// Reads a VTK XML PolyData file (.vtp): ascii, binary (base64) and appended (raw or base64) data,
// UInt32 or UInt64 headers, vtkZLibDataCompressor, both byte orders; all numeric element types.
// Triangle strips are converted to triangles and appended to polys. Validates every index.
PolyData read_vtp(const std::filesystem::path& path, const ReadLimits& limits = default_limits());

// Writes a VTK XML PolyData file, binary base64 with zlib compression when `compress` (the form
// VTK itself writes by default), else ascii. Atomic (temporary, then rename).
void write_vtp(const std::filesystem::path& path, const PolyData& data, bool compress = true);

}  // namespace endoproto::vtk
