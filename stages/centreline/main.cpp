// endoproto-centreline GRID --out OUT: the duct's centreline tree with radii, from a signed
// distance grid (and optionally the devoxelised mesh whose caps mark the openings).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/common/points_arg.hpp"
#include "stages/common/triple.hpp"

namespace {

using endoproto::Frame;

// "X,Y,Z" in mm; throws std::invalid_argument naming the option.
nlohmann::json point_json(const Eigen::Vector3d& p, Frame frame) {
  const Eigen::Vector3d q = endoproto::convert_point(p, Frame::LPS, frame);
  return {q.x(), q.y(), q.z()};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Extract a duct's centreline tree with radii from its signed distance grid (mm, negative "
      "inside the lumen). Without --source/--targets the ends are found automatically: openings "
      "at the grid border or on mesh caps, and blind tips; the source is then the opening with "
      "the largest radius. Points on the command line are LPS mm.",
      "endoproto-centreline"};
  std::string grid_path, out_path, mesh_path, report_path, source_text, targets_text;
  std::string frame = "lps", input_frame = "lps";
  endoproto::CentrelineOptions options;
  endoproto::cli::CommonFlags common;
  endoproto::cli::add_common_flags(app, common);
  app.add_option("grid", grid_path, "Signed distance grid (.nrrd .nhdr .mha .mhd)")->required();
  app.add_option("--out", out_path, "Centreline output (.vtp .csv .json .mrk.json)")
      ->required()
      ->check(CLI::Validator(
          [](std::string& path) -> std::string {
            return endoproto::is_centreline_path(path)
                       ? std::string()
                       : "'" + path + "' is not a centreline encoding (.vtp .csv .json .mrk.json)";
          },
          "CENTRELINE"));
  app.add_option("--mesh", mesh_path,
                 "Devoxelised surface whose cap faces (FaceLabel 1) mark the duct's openings");
  app.add_option("--input-frame", input_frame,
                 "Frame of the mesh file's coordinates when it carries no frame tag")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--frame", frame, "Frame of the written centreline's and report's coordinates")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--source", source_text,
                 std::string("Source point, ") + endoproto::cli::kPointForms + "; default: widest opening");
  app.add_option("--targets", targets_text,
                 std::string("Target points, ") + endoproto::cli::kPointsForms + "; default: every other end found");
  app.add_option("--step", options.step_mm, "Spacing of the output points (mm)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--min-branch-length", options.min_branch_length_mm,
                 "Leaf branches shorter than this (mm) or than 2 radii of their parent are pruned")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--report", report_path, "Report (JSON): branches, lengths, radii, tortuosity, timings");
  app.add_option("--threads", options.threads, "Threads: the centring in parallel, the geodesic distances beside the weighted paths (0: all cores)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();

  return endoproto::cli::run(app, argc, argv, [&] {
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    const Frame out_frame = *endoproto::parse_frame(frame);
    if (!source_text.empty()) options.source_mm = endoproto::cli::parse_point("--source", source_text);
    if (!targets_text.empty()) options.targets_mm = endoproto::cli::parse_points("--targets", targets_text);
    options.where = grid_path;

    const endoproto::DistanceGrid grid = endoproto::read_distance_grid(grid_path);
    endoproto::SurfaceMesh mesh;
    if (!mesh_path.empty()) {
      endoproto::MeshReadOptions mo;
      mo.file_frame = *endoproto::parse_frame(input_frame);
      mesh = endoproto::read_mesh(mesh_path, mo);
    }
    const double t_read = std::chrono::duration<double>(Clock::now() - t0).count();

    const endoproto::CentrelineResult result =
        endoproto::extract_centreline(grid, options, mesh_path.empty() ? nullptr : &mesh);
    const auto t1 = Clock::now();
    endoproto::CentrelineWriteOptions wo;
    wo.file_frame = out_frame;
    endoproto::write_centreline(out_path, result.centreline, wo);
    endoproto::cli::log_event("output", {{"kind", "centreline"}, {"path", out_path}});
    const double t_write = std::chrono::duration<double>(Clock::now() - t1).count();
    const double t_total = std::chrono::duration<double>(Clock::now() - t0).count();

    const endoproto::CentrelineReport& rep = result.report;
    int bifurcations = 0, ends = 0;
    for (const auto& n : result.centreline.nodes) {
      bifurcations += n.kind == endoproto::NodeKind::Bifurcation;
      ends += n.kind == endoproto::NodeKind::End;
    }
    double length = 0.0, rmin = INFINITY, rmax = 0.0;
    for (const auto& b : rep.branches) {
      length += b.length_mm;
      rmin = std::min(rmin, b.radius_min_mm);
      rmax = std::max(rmax, b.radius_max_mm);
    }

    if (!report_path.empty()) {
      nlohmann::json j;
      j["format"] = "endoproto-centreline-report";
      j["version"] = 1;
      j["frame"] = endoproto::frame_name(out_frame);
      j["units"] = "mm";
      j["input"] = {{"grid", grid_path},
                    {"mesh", mesh_path.empty() ? nlohmann::json(nullptr) : nlohmann::json(mesh_path)},
                    {"size", {grid.geometry.size[0], grid.geometry.size[1], grid.geometry.size[2]}},
                    {"spacing_mm", {grid.geometry.spacing_mm[0], grid.geometry.spacing_mm[1], grid.geometry.spacing_mm[2]}}};
      nlohmann::json params = {{"step_mm", options.step_mm},
                               {"min_branch_length_mm", options.min_branch_length_mm},
                               {"source", options.source_mm ? point_json(*options.source_mm, out_frame)
                                                            : nlohmann::json(nullptr)}};
      params["targets"] = nlohmann::json::array();
      for (const auto& t : options.targets_mm) params["targets"].push_back(point_json(t, out_frame));
      j["parameters"] = params;
      j["lumen_voxels"] = rep.lumen_voxels;
      j["components"] = rep.components;
      j["component_voxels"] = rep.component_voxels;
      j["ends"] = nlohmann::json::array();
      for (const auto& e : rep.ends)
        j["ends"].push_back({{"kind", endoproto::end_kind_name(e.kind)},
                             {"position", point_json(e.position_mm, out_frame)},
                             {"radius_mm", e.radius_mm},
                             {"source", e.is_source},
                             {"used", e.used},
                             {"note", e.note}});
      j["counts"] = {{"branches", result.centreline.branches.size()},
                     {"bifurcations", bifurcations},
                     {"ends", ends},
                     {"points", result.centreline.point_count()},
                     {"pruned_branches", rep.pruned_branches}};
      j["total_length_mm"] = length;
      j["branches"] = nlohmann::json::array();
      for (const auto& b : rep.branches)
        j["branches"].push_back({{"start_node", b.start_node},
                                 {"end_node", b.end_node},
                                 {"points", b.points},
                                 {"length_mm", b.length_mm},
                                 {"chord_mm", b.chord_mm},
                                 {"tortuosity", b.tortuosity},
                                 {"radius_mm", {{"mean", b.radius_mean_mm}, {"min", b.radius_min_mm}, {"max", b.radius_max_mm}}},
                                 {"curvature_per_mm", {{"mean", b.curvature_mean_per_mm}, {"max", b.curvature_max_per_mm}}}});
      j["notes"] = rep.notes;
      nlohmann::json timings = {{"read", t_read}};
      for (const auto& [name, s] : rep.timings_s) timings[name] = s;
      timings["extract_total"] = rep.total_s;
      timings["write"] = t_write;
      timings["total"] = t_total;
      j["timings_s"] = timings;
      endoproto::write_file_atomic(report_path, j.dump(2) + "\n");
      endoproto::cli::log_event("output", {{"kind", "report"}, {"path", report_path}});
    }

    char line[512];
    std::snprintf(line, sizeof line,
                  "%zu branches, %d bifurcations, %d ends, %.1f mm, radius %.2f-%.2f mm, "
                  "extract %.0f ms (total %.0f ms) -> %s",
                  result.centreline.branches.size(), bifurcations, ends, length, rmin, rmax,
                  1e3 * rep.total_s, 1e3 * t_total, out_path.c_str());
    if (!common.quiet) std::cout << line << "\n";
    return 0;
  });
}
