// Reading and writing Centreline files, by extension:
//   .vtp       VMTK-compatible: one polyline per branch, point array MaximumInscribedSphereRadius
//              (plus Abscissas, FrenetTangent arrays and our BranchStartNode/EndNode cell data)
//   .csv       one row per point: branch,index,x_mm,y_mm,z_mm,radius_mm,arc_mm,tx,ty,tz
//              with a "# frame: LPS" comment line
//   .json      the whole graph (nodes with kinds, branches with points), with "frame"
//   .mrk.json  3D Slicer markups (write only): one curve markup per branch, coordinateSystem
// Frames: like meshes, a .vtp carries no reliable tag; VMTK files are RAS. CSV/JSON/mrk.json
// record their frame and the reader honours it.
#pragma once

#include <filesystem>

#include "formats/centreline.hpp"
#include "formats/frame.hpp"
#include "formats/limits.hpp"

namespace endoproto {

struct CentrelineReadOptions {
  Frame file_frame = Frame::LPS;  // for .vtp without a SPACE tag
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
