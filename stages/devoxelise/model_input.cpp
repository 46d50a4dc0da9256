#include "stages/devoxelise/model_input.hpp"

#include <sys/resource.h>

#include <chrono>
#include <iostream>

#include "formats/distance_grid_io.hpp"
#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace endoproto {

namespace {

using Clock = std::chrono::steady_clock;

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json report_json(const SurfaceModelReport& r, const ModelRun& run,
                           const std::vector<std::pair<std::string, std::string>>& outputs,
                           const std::vector<StepTime>& timings) {
  using nlohmann::json;
  json j;
  j["input"] = {{"path", run.input},
                {"kind", "surface model"},
                {"file_frame", frame_name(run.input_frame)},
                {"unit", run.unit},
                {"vertices", r.input_vertices},
                {"faces", r.input_faces},
                {"frame", "LPS"}};
  j["parameters"] = {{"grid_spacing_mm", run.params.grid_spacing_mm}, {"band_mm", r.band_mm}, {"threads", r.threads}};
  j["model"] = {{"dropped_degenerate_faces", r.dropped_faces},
                {"boundary_loops", r.boundary_loops},
                {"loops_capped", r.loops_capped},
                {"loops_closed_as_wall", r.loops_closed},
                {"loops_left_open", r.loops_left_open},
                {"cap_face_groups", r.cap_groups},
                {"pieces_dropped", r.pieces_dropped},
                {"reoriented", r.reoriented}};
  j["lumen_volume_mm3"] = r.mesh.enclosed_volume_mm3;
  j["mesh"] = mesh_measures_json(r.mesh);
  const ImageGeometry& G = r.grid;
  j["grid"] = {{"size", {G.size[0], G.size[1], G.size[2]}},
               {"spacing_mm", vec(G.spacing_mm)},
               {"origin_mm", vec(G.origin_mm)},
               {"band_candidates", r.band.candidates},
               {"exact_points", r.band.exact_points},
               {"sign_disagreements", r.band.sign_disagreements},
               {"band_winding_number", {r.band_winding_min, r.band_winding_max}},
               {"winding_evaluations", r.winding_evaluations + r.outer_regions},
               {"ambiguous_runs", r.ambiguous_runs},
               {"outer_regions", r.outer_regions},
               {"inside_regions", r.inside_regions},
               {"min_mm", r.grid_min_mm},
               {"max_mm", r.grid_max_mm}};
  add_outputs_and_timings(j, outputs, timings);
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  j["memory"] = {{"peak_mib", static_cast<double>(u.ru_maxrss) / 1024.0}};
  return j;
}

}  // namespace

void add_outputs_and_timings(nlohmann::json& j, const std::vector<std::pair<std::string, std::string>>& outputs,
                             const std::vector<StepTime>& timings) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [k, v] : outputs) out[k] = v;
  j["outputs"] = out;
  nlohmann::json t = nlohmann::json::object();
  double total = 0.0;
  for (const auto& s : timings) {
    t[s.step] = s.seconds;
    total += s.seconds;
  }
  t["total"] = total;
  j["timings_s"] = t;
}

nlohmann::json mesh_measures_json(const MeshMeasures& m) {
  return {{"vertices", m.vertices},
          {"faces", m.faces},
          {"area_mm2", m.area_mm2},
          {"enclosed_volume_mm3", m.enclosed_volume_mm3},
          {"boundary_edges", m.boundary_edges},
          {"nonmanifold_edges", m.nonmanifold_edges},
          {"nonmanifold_vertices", m.nonmanifold_vertices},
          {"misoriented_edges", m.misoriented_edges},
          {"degenerate_faces", m.degenerate_faces},
          {"euler_characteristic", m.euler_characteristic},
          {"components", m.components},
          {"genus", m.genus()},
          {"cap_faces", m.cap_faces}};
}

double millimetres_per(const std::string& unit) {
  if (unit == "mm") return 1.0;
  if (unit == "cm") return 10.0;
  if (unit == "m") return 1000.0;
  return 0.0;
}

int devoxelise_model(const ModelRun& run, AtomicFileSet& files, cli::StepProgress& printer) {
  std::vector<StepTime> timings;
  auto t0 = Clock::now();
  printer("read", 0.0);
  MeshReadOptions ro;
  ro.file_frame = run.input_frame;
  SurfaceMesh model = read_mesh(run.input, ro);
  printer("read", 1.0);
  timings.push_back({"read", std::chrono::duration<double>(Clock::now() - t0).count()});

  SurfaceModelParams params = run.params;
  params.unit_mm = millimetres_per(run.unit);
  params.where = run.input;
  SurfaceModelResult result =
      surface_model_distance(std::move(model), params, [&](std::string_view step, double f) { printer(step, f); });
  timings.insert(timings.end(), result.report.timings.begin(), result.report.timings.end());

  t0 = Clock::now();
  printer("write", 0.0);
  std::vector<std::pair<std::string, std::string>> outputs;
  MeshWriteOptions mo;
  mo.file_frame = run.output_frame;
  files.write(run.mesh_path, [&](const std::filesystem::path& t) { write_mesh(t, result.mesh, mo); });
  outputs.push_back({"mesh", run.mesh_path});
  if (!run.mask_path.empty()) {
    // The lumen on the distance grid: the report's slices draw its contour over the scan.
    Volume mask;
    mask.geometry = result.grid.geometry;
    std::vector<std::uint8_t> v(result.grid.distance_mm.size());
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = result.grid.distance_mm[i] < 0.0f ? 1 : 0;
    mask.voxels = std::move(v);
    VolumeWriteOptions vo;
    vo.compress = true;
    files.write(run.mask_path, [&](const std::filesystem::path& t) { write_volume(t, mask, vo); });
    outputs.push_back({"mask", run.mask_path});
  }
  {
    validate_distance_grid(result.grid, run.grid_path);
    Volume grid_volume;
    grid_volume.geometry = result.grid.geometry;
    grid_volume.voxels = std::move(result.grid.distance_mm);
    VolumeWriteOptions vo;
    vo.compress = run.compress;
    files.write(run.grid_path, [&](const std::filesystem::path& t) { write_volume(t, grid_volume, vo); });
    outputs.push_back({"grid", run.grid_path});
  }
  printer("write", 1.0);
  timings.push_back({"write", std::chrono::duration<double>(Clock::now() - t0).count()});
  if (!run.report_path.empty()) {
    outputs.push_back({"report", run.report_path});
    const std::string text = report_json(result.report, run, outputs, timings).dump(2) + "\n";
    files.write(run.report_path, [&](const std::filesystem::path& t) { write_file_atomic(t, text); });
  }
  files.commit();
  for (const auto& [kind, path] : outputs) {
    std::cout << kind << ": " << path << "\n";
    cli::log_event("output", {{"kind", kind}, {"path", path}});
  }
  return 0;
}

}  // namespace endoproto
