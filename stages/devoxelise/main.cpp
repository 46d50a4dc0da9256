// endoproto-devoxelise INPUT --mesh OUT --grid OUT [options]: the devoxelise stage's command
// line. Reads the volume, runs the library, writes every output to a temporary name beside its
// target and renames them all at the end, so a failed run leaves no output behind.
#include <CLI/CLI.hpp>
#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "formats/distance_grid_io.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/slicer_segmentation.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/common/points_arg.hpp"
#include "stages/common/triple.hpp"
#include "stages/devoxelise/devoxelise.hpp"
#include "stages/devoxelise/model_input.hpp"
#include "stages/devoxelise/label_selection.hpp"
#include "stages/devoxelise/mask_level_set.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using Clock = std::chrono::steady_clock;

namespace {

// A malformed value is a failure of the run here (exit 1), as the other checks of its flags are.
Eigen::Vector3d parse_xyz(const std::string& text, const char* option) {
  const auto v = cli::parse_triple<double, std::runtime_error>(option, text, cli::expected_triple("three numbers X,Y,Z"));
  return {v[0], v[1], v[2]};
}

void require_extension(const std::string& path, const char* option, const std::set<std::string>& allowed) {
  const std::string ext = file_extension(path);
  if (allowed.count(ext)) return;
  std::string list;
  for (const auto& a : allowed) list += (list.empty() ? "" : " ") + a;
  fail(path, option, "unsupported extension '" + ext + "' (expected one of: " + list + ")");
}

// Peak resident memory of the process so far, MiB (Linux reports kilobytes).
double peak_memory_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

nlohmann::json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
template <class T> nlohmann::json arr3(const std::array<T, 3>& a) { return {a[0], a[1], a[2]}; }

nlohmann::json seeded_json(const SeededSegmentReport& s, const DevoxeliseParams& p) {
  nlohmann::json seeds = nlohmann::json::array();
  for (const auto& q : p.seeds_mm) seeds.push_back(vec(q));
  const IntensityModel& m = s.model;
  nlohmann::json per_seed = nlohmann::json::array();
  for (const auto& w : m.seeds)
    per_seed.push_back({{"median", w.median}, {"sigma", w.sigma}, {"peak", w.peak}, {"background", w.background},
                        {"window", {w.lo, w.hi}}, {"edge", w.edge}});
  return {{"method", "minimal paths from the first seed, region grown within the window, a radius bound and a "
                     "radius-adaptive opening, half-maximum edge, curvature flow"},
          {"seeds_mm", seeds},
          {"intensity_model",
           {{"median", m.median}, {"sigma", m.sigma}, {"background", m.background}, {"window", {m.lo, m.hi}},
            {"window_given", m.window_given}, {"edge", m.edge}, {"seeds", per_seed}}},
          {"roi", {{"begin", arr3(s.roi_begin)}, {"size", arr3(s.roi_size)}}},
          {"path", {{"voxels", s.path_voxels}, {"length_mm", s.path_length_mm},
                    {"radius_mm", {{"min", s.radius_min_mm}, {"median", s.radius_median_mm}, {"max", s.radius_max_mm}}}}},
          {"voxels", {{"window", s.window_voxels}, {"core", s.core_voxels}, {"edge", s.edge_voxels}}}};
}

nlohmann::json report_json(const DevoxeliseReport& r, const std::string& input, const DevoxeliseParams& p,
                           const std::vector<std::pair<std::string, std::string>>& outputs,
                           const std::vector<StepTime>& timings, double peak_before_write_mib) {
  using nlohmann::json;
  json j;
  j["input"] = {{"path", input},
                {"size", arr3(r.scan.size)},
                {"spacing_mm", vec(r.scan.spacing_mm)},
                {"origin_mm", vec(r.scan.origin_mm)},
                {"direction", {vec(r.scan.direction.col(0)), vec(r.scan.direction.col(1)), vec(r.scan.direction.col(2))}},
                {"pixel_type", pixel_type_name(r.pixel_type)},
                {"data_range", {r.data_min, r.data_max}},
                {"frame", "LPS"}};
  j["parameters"] = {{"iso", r.iso},
                     {"iso_from_otsu", r.iso_from_otsu},
                     {"inside", r.inside == InsideSide::Above ? "above" : "below"},
                     {"seed_mm", r.seed_mm ? vec(*r.seed_mm) : json(nullptr)},
                     {"smooth_sigma_mm", r.smooth_sigma_mm},
                     {"grid_spacing_mm", vec(r.grid.spacing_mm)},
                     {"band_mm", r.band_mm},
                     {"threads", r.threads},
                     {"cleanup", p.cleanup},
                     {"remesh_edge_mm", p.cleanup ? p.cleanup_options.remesh_edge_mm : 0.0}};
  if (r.seeded) j["seeded"] = seeded_json(*r.seeded, p);
  j["lumen"] = {{"method", r.seeded ? "seeded" : "threshold"},
                {"volume_mm3", r.lumen_volume_mm3},
                {"genus", r.mesh.genus()},
                {"components", r.mesh.components}};
  j["voxels"] = {{"below_threshold", r.counts.threshold_voxels},
                 {"components", r.counts.components},
                 {"kept_component", r.counts.component_voxels},
                 {"holes_filled", r.counts.hole_voxels},
                 {"lumen", r.counts.kept_voxels},
                 {"seed_voxel", r.counts.seed_voxel[0] >= 0 ? arr3(r.counts.seed_voxel) : json(nullptr)}};
  j["lumen_volume_mm3"] = r.lumen_volume_mm3;
  j["mesh"] = mesh_measures_json(r.mesh);
  j["grid"] = {{"size", arr3(r.grid.size)},
               {"spacing_mm", vec(r.grid.spacing_mm)},
               {"origin_mm", vec(r.grid.origin_mm)},
               {"resampled", !r.grid_is_scan_grid},
               {"band_candidates", r.band.candidates},
               {"exact_points", r.band.exact_points},
               {"sign_disagreements", r.band.sign_disagreements},
               {"min_mm", r.grid_min_mm},
               {"max_mm", r.grid_max_mm}};
  add_outputs_and_timings(j, outputs, timings);
  j["memory"] = {{"peak_before_write_mib", peak_before_write_mib},
                 {"peak_mib", peak_memory_mib()},
                 {"input_as_float32_mib", static_cast<double>(r.scan.voxel_count()) * 4.0 / (1024.0 * 1024.0)}};
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Devoxelise a scan: segment the duct's lumen, extract its watertight surface mesh (caps "
      "flagged where it leaves the volume) and an exact signed-distance grid (mm, negative inside) "
      "whose zero level set is the mesh. Points are LPS mm (the project frame).",
      "endoproto-devoxelise"};
  std::string input, mesh_path, grid_path, mask_path, report_path, inside = "above", seed_text, frame = "lps",
                                                                    slice_spacing_text;
  double iso = 0.0, smooth = 0.0, grid_spacing = 0.0, band = 0.0, remesh = 0.0;
  bool otsu = false, cleanup = false, compress = false;
  int threads = 0;
  app.add_option("input", input,
                 "Volume to read: .mha .mhd .nrrd .nhdr .nii .nii.gz, a DICOM folder, or a folder or glob of slices; "
                 "or a surface model of the lumen: .vtp .stl .ply .obj .vtk (needs --grid-spacing)")
      ->required();
  std::string input_frame = "lps", input_unit = "mm";
  app.add_option("--input-frame", input_frame, "Surface model: frame of its coordinates when the file carries no tag")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--input-unit", input_unit, "Surface model: unit of its coordinates (SimVascular: cm)")
      ->check(CLI::IsMember({"mm", "cm", "m"}))
      ->capture_default_str();
  app.add_option("--mesh", mesh_path, "Output surface mesh (.vtp .stl .ply .obj .vtk)")->required();
  app.add_option("--grid", grid_path, "Output signed-distance grid, float32 mm (.nrrd .mha)")->required();
  auto* iso_opt = app.add_option("--iso", iso, "Intensity of the wall (default: Otsu's threshold)");
  auto* otsu_opt = app.add_flag("--otsu", otsu, "Threshold by Otsu's method (the default)");
  iso_opt->excludes(otsu_opt);
  app.add_option("--inside", inside,
                 "Which side of the iso value is the lumen: above (bright lumen, MR/CT angiography) or "
                 "below (a level set, negative inside, with --iso 0)")
      ->check(CLI::IsMember({"above", "below"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--seed", seed_text, std::string("Keep the component holding this point, ") + cli::kPointForms +
                                          " (default: the largest)");
    std::string seeds_text, window_text;
  auto* seeds_opt = app.add_option("--seeds", seeds_text,
                                   std::string("Two or more points in the lumen, the first at the source, ") + cli::kPointsForms +
                                       ": segments the duct joining them (excludes --iso, --otsu, --seed)");
  seeds_opt->excludes(iso_opt)->excludes(otsu_opt);
  app.add_option("--window", window_text, "LO,HI in the scan's intensity units: the seeded core window (default: from the seeds' neighbourhoods)")
      ->needs(seeds_opt);
  app.add_option("--mask", mask_path, "Output lumen mask, uint8 0/1 on the scan grid (.nrrd .mha .nii .nii.gz)");
  app.add_option("--smooth", smooth, "Gaussian pre-smoothing sigma, mm (0 = none; with --seeds, 0 = 1 mm)")->capture_default_str();
  app.add_option("--grid-spacing", grid_spacing, "Isotropic grid spacing, mm (default: the scan's spacing; required for a surface model)");
  app.add_option("--band", band, "Half-width of the exact narrow band, mm (default: 3 grid voxels, at least half a voxel's diagonal)");
  app.add_option("--report", report_path, "Output JSON report: inputs, parameters, counts, mesh stats, timings");
  app.add_option("--threads", threads, "Threads (0 = all cores)")->capture_default_str();
  app.add_flag("--cleanup", cleanup, "Clean the mesh with CGAL (degenerate faces, orientation)");
  app.add_option("--remesh", remesh, "Isotropic CGAL remeshing to this edge length, mm (implies --cleanup; 0 = off)")
      ->capture_default_str();
  app.add_flag("--compress", compress, "Compress the distance grid (smaller file, slower write)");
  app.add_option("--frame", frame, "Frame of the mesh file's coordinates")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--slice-spacing", slice_spacing_text, "SX,SY,SZ in mm for slice folders, which carry no geometry");
  std::string series;
  cli::add_series_flag(app, series);
  std::int64_t label = 0;
  std::string segment;
  auto* label_opt = app.add_option("--label", label,
                                   "The input is an integer label map (nnU-Net, TotalSegmentator): take label N, "
                                   "its surface smoothed within its voxels; the grid and mask cover its box + 8 voxels");
  auto* segment_opt = app.add_option("--segment", segment,
                                     "The input is a 3D Slicer .seg.nrrd: take the segment of this name, as --label");
  for (auto* o : {label_opt, segment_opt})
    o->excludes(iso_opt)->excludes(otsu_opt)->excludes("--inside")->excludes("--smooth");
  label_opt->excludes(segment_opt);
  for (auto* o : {label_opt, segment_opt}) o->excludes(seeds_opt);
  cli::CommonFlags common;
  cli::add_common_flags(app, common);
  return cli::run(app, argc, argv, [&]() -> int {
  AtomicFileSet files;
  cli::StepProgress printer("devoxelise", common);
  try {
    require_extension(mesh_path, "--mesh", {".vtp", ".stl", ".ply", ".obj", ".vtk"});
    require_extension(grid_path, "--grid", {".nrrd", ".mha"});
    if (!mask_path.empty()) require_extension(mask_path, "--mask", {".nrrd", ".mha", ".nii", ".nii.gz"});
    if (!report_path.empty()) require_extension(report_path, "--report", {".json"});
    {
      std::set<fs::path> seen;
      for (const auto& p : {mesh_path, grid_path, mask_path, report_path}) {
        if (p.empty()) continue;
        const fs::path norm = fs::absolute(p).lexically_normal();
        // Illegal combinations of flags: usage errors.
        if (!seen.insert(norm).second) throw cli::UsageError(p + ": the same file is named by two outputs");
        if (norm == fs::absolute(input).lexically_normal())
          throw cli::UsageError(p + ": an output would overwrite the input");
      }
    }

    if (is_mesh_path(input)) {
      if (iso_opt->count() || otsu || app.count("--inside") || !seed_text.empty() || !seeds_text.empty() ||
          !window_text.empty() || !series.empty() || label_opt->count() || segment_opt->count() ||
          app.count("--smooth") || cleanup || remesh > 0.0 || !slice_spacing_text.empty())
        throw cli::UsageError("--iso, --otsu, --inside, --seed, --seeds, --window, --series, --label, --segment, "
                              "--smooth, --cleanup, --remesh and --slice-spacing apply to a scan, not to a surface model");
      if (app.count("--grid-spacing") == 0) throw cli::UsageError("--grid-spacing: required for a surface model");
      ModelRun run{input, mesh_path, grid_path, mask_path, report_path, *parse_frame(input_frame), *parse_frame(frame),
                   input_unit, compress, {}};
      run.params.grid_spacing_mm = grid_spacing;
      if (app.count("--band") > 0) run.params.band_mm = band;
      run.params.threads = threads;
      return devoxelise_model(run, files, printer);
    }
    if (app.count("--input-frame") || app.count("--input-unit"))
      throw cli::UsageError("--input-frame and --input-unit apply to a surface model, not to a scan");

    DevoxeliseParams params;
    if (iso_opt->count() > 0) params.iso = iso;
    params.inside = (inside == "below" || inside == "BELOW") ? InsideSide::Below : InsideSide::Above;
        if (!seed_text.empty()) params.seed_mm = cli::parse_point("--seed", seed_text);
    if (!seeds_text.empty()) {
      if (params.seed_mm) throw cli::UsageError("--seeds excludes --seed");
      params.seeds_mm = cli::parse_points("--seeds", seeds_text);
      if (params.seeds_mm.size() < 2) fail(input, "--seeds", "needs two or more points X,Y,Z;X,Y,Z, got '" + seeds_text + "'");
    }
    if (!window_text.empty()) {
      // Two numbers: the triple parser on "LO,HI,0".
      const auto w = cli::parse_triple<double, std::runtime_error>(
          "--window", window_text + ",0", [&](const std::string&, auto) { return "expected LO,HI, got '" + window_text + "'"; });
      params.window = std::array<double, 2>{w[0], w[1]};
    }
    params.smooth_sigma_mm = smooth;
    if (app.count("--grid-spacing") > 0) params.grid_spacing_mm = grid_spacing;
    if (app.count("--band") > 0) params.band_mm = band;
    params.threads = threads;
    params.cleanup = cleanup || remesh > 0.0;
    params.cleanup_options.remesh_edge_mm = remesh;
    params.where = input;

    VolumeReadOptions read_options;
    read_options.dicom_series = series;
    if (!slice_spacing_text.empty()) read_options.slice_spacing_mm = parse_xyz(slice_spacing_text, "--slice-spacing");
    std::vector<StepTime> timings;
    auto t0 = Clock::now();
    printer("read", 0.0);
    // An existing segmentation: the structure's mask becomes a smooth level set, negative inside.
    Volume volume;
    if (label_opt->count() > 0)
      volume = mask_level_set(label_mask(read_volume(input, read_options), label, input), {.threads = threads}, input);
    else if (segment_opt->count() > 0)
      volume = mask_level_set(segment_mask(read_slicer_segmentation(input), segment, input), {.threads = threads}, input);
    else
      volume = read_volume(input, read_options);
    if (label_opt->count() > 0 || segment_opt->count() > 0) {
      params.iso = 0.0;
      params.inside = InsideSide::Below;
    }
    printer("read", 1.0);
    timings.push_back({"read", std::chrono::duration<double>(Clock::now() - t0).count()});

    DevoxeliseResult result =
        devoxelise(std::move(volume), params, [&](std::string_view step, double f) { printer(step, f); });
    timings.insert(timings.end(), result.report.timings.begin(), result.report.timings.end());
    const double peak_before_write = peak_memory_mib();

    t0 = Clock::now();
    printer("write", 0.0);
    std::vector<std::pair<std::string, std::string>> outputs;
    // Smallest first, each freed once written, so that the grid - the largest - is written with
    // nothing else held (peak memory).
    {
      MeshWriteOptions mo;
      mo.file_frame = *parse_frame(frame);
      files.write(mesh_path, [&](const fs::path& t) { write_mesh(t, result.mesh, mo); });
      outputs.push_back({"mesh", mesh_path});
      result.mesh = SurfaceMesh{};
    }
    if (!mask_path.empty()) {
      VolumeWriteOptions vo;
      vo.compress = true;
      files.write(mask_path, [&](const fs::path& t) { write_volume(t, result.mask, vo); });
      outputs.push_back({"mask", mask_path});
    }
    result.mask = Volume{};
    {
      // write_distance_grid would copy the grid into a volume; moving it in saves that copy.
      validate_distance_grid(result.grid, grid_path);
      Volume grid_volume;
      grid_volume.geometry = result.grid.geometry;
      grid_volume.voxels = std::move(result.grid.distance_mm);
      result.grid = DistanceGrid{};
      VolumeWriteOptions vo;
      vo.compress = compress;
      files.write(grid_path, [&](const fs::path& t) { write_volume(t, grid_volume, vo); });
      outputs.push_back({"grid", grid_path});
    }
    printer("write", 1.0);
    timings.push_back({"write", std::chrono::duration<double>(Clock::now() - t0).count()});
    if (!report_path.empty()) {
      outputs.push_back({"report", report_path});
      nlohmann::json report = report_json(result.report, input, params, outputs, timings, peak_before_write);
      if (label_opt->count() > 0) report["parameters"]["label"] = label;
      if (segment_opt->count() > 0) report["parameters"]["segment"] = segment;
      const std::string text = report.dump(2) + "\n";
      files.write(report_path, [&](const fs::path& t) { write_file_atomic(t, text); });
    }
    files.commit();
    for (const auto& [kind, path] : outputs) {
      std::cout << kind << ": " << path << "\n";
      cli::log_event("output", {{"kind", kind}, {"path", path}});
    }
    return 0;
  } catch (...) {
    printer.finish();
    throw;
  }
  });
}
