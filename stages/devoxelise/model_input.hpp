// The devoxelise program's path for a surface model (.vtp .stl .ply .obj .vtk) in place of a
// scan: reads it in its frame and unit, runs surface_model_distance, writes the capped mesh, the
// grid, the optional mask (grid < 0 on the grid) and the report through `files`. Program code,
// not library: it opens files and builds the report.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/devoxelise/surface_distance.hpp"

namespace endoproto {

struct ModelRun {
  std::string input, mesh_path, grid_path, mask_path, report_path;
  Frame input_frame = Frame::LPS;  // the model file's frame when it carries no tag
  Frame output_frame = Frame::LPS; // of the mesh written
  std::string unit = "mm";         // mm, cm or m
  bool compress = false;
  SurfaceModelParams params;
};

// Millimetres per unit for "mm", "cm", "m"; 0 for another name.
double millimetres_per(const std::string& unit);

// Returns the exit code (0); throws FormatError on a bad model, as the scan path does.
int devoxelise_model(const ModelRun& run, AtomicFileSet& files, cli::StepProgress& printer);

}  // namespace endoproto

#include <nlohmann/json.hpp>

namespace endoproto {

// The report's "mesh" object, and its "outputs" and "timings_s" (with their total), for both
// input kinds.
nlohmann::json mesh_measures_json(const MeshMeasures& m);
void add_outputs_and_timings(nlohmann::json& j, const std::vector<std::pair<std::string, std::string>>& outputs,
                             const std::vector<StepTime>& timings);

}  // namespace endoproto
