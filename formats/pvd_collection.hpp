// A ParaView data collection (.pvd): a time series of VTK XML files that ParaView plays, each
// step naming its time (s) and, where several datasets make up one step, their part numbers.
// File names are written as given (relative to the .pvd's folder, as ParaView reads them).
//
//   <VTKFile type="Collection" version="0.1">
//     <Collection>
//       <DataSet timestep="0.5" part="0" file="run-series/duct_00050.vtp"/> ...
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace endoproto {

struct PvdDataSet {
  double time_s = 0.0;
  int part = 0;
  std::string file;
};

// Writes atomically (temporary, rename). Throws FormatError(path, ...) for a non-finite time, a
// negative part or a file name holding a character XML would have to escape (<, >, &, ").
void write_pvd_collection(const std::filesystem::path& path, const std::vector<PvdDataSet>& datasets);

}  // namespace endoproto
