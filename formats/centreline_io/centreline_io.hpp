// Reading and writing Centreline files, by extension:
//   .vtp       VMTK-compatible: one polyline per branch, point array MaximumInscribedSphereRadius
//              (plus Abscissas, FrenetTangent arrays and our BranchStartNode/EndNode cell data)
//   .csv       one row per point: branch,index,x_mm,y_mm,z_mm,radius_mm,arc_mm,tx,ty,tz
//              with a "# frame: LPS" comment line
//   .json      the whole graph (nodes with kinds, branches with points), with "frame"
//   .mrk.json  3D Slicer markups: one curve markup per branch, coordinateSystem, radius as the
//              per-point measurement "Radius"; reading rebuilds nodes, arcs and tangents
// Frames: like meshes, a .vtp carries no reliable tag; VMTK files are RAS. Our .vtp records its
// frame as the field string array "SPACE" (as formats/vtk defines it), CSV/JSON/mrk.json record
// theirs too, and the reader honours a recorded frame over options.file_frame.
// Readers validate the result (validate_centreline) and refuse a file without branches.
#pragma once

#include <filesystem>

#include "formats/centreline.hpp"
#include "formats/frame.hpp"
#include "formats/limits.hpp"

namespace endoproto {

struct CentrelineReadOptions {
  Frame file_frame = Frame::LPS;  // for .vtp without a SPACE tag and .csv without a frame comment
  ReadLimits limits = default_limits();
};

struct CentrelineWriteOptions {
  Frame file_frame = Frame::LPS;
};

Centreline read_centreline(const std::filesystem::path& path, const CentrelineReadOptions& options = {});
void write_centreline(const std::filesystem::path& path, const Centreline& c,
                      const CentrelineWriteOptions& options = {});
bool is_centreline_path(const std::filesystem::path& path);

}  // namespace endoproto
