// endoproto-render: what the endoscope's head sees, ray-cast from the duct's wall mesh under a
// headlight, along the centreline or along a simulated trajectory; PNG frames or an MP4 video.
// With --view overview: the duct seen from outside with its centreline coloured by radius, or the
// simulated chain at chosen times coloured by contact force; PNG pictures with a colour bar.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <regex>
#include <string>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/duct_motion.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/trajectory_io.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/render/camera_path.hpp"
#include "stages/render/frame_output.hpp"
#include "stages/render/head_camera.hpp"
#include "stages/render/moving_duct.hpp"
#include "stages/render/overview.hpp"
#include "stages/render/overview_legend.hpp"
#include "stages/render/overview_scene.hpp"
#include "stages/render/renderer.hpp"

namespace {

using namespace endoproto;
using namespace endoproto::render;
using Clock = std::chrono::steady_clock;

const std::regex kSizePattern("([0-9]{1,5})x([0-9]{1,5})");

std::string check_size(const std::string& text) {
  std::smatch m;
  if (!std::regex_match(text, m, kSizePattern)) return "expected WIDTHxHEIGHT, e.g. 640x480";
  const int w = std::stoi(m[1]), h = std::stoi(m[2]);
  if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide ||
      static_cast<long long>(w) * h > kMaxImagePixels)
    return "each side must be in [1, " + std::to_string(kMaxImageSide) + "] and the image at most " +
           std::to_string(kMaxImagePixels) + " pixels";
  return {};
}

std::string snapshot_file_name(std::size_t index) {
  char name[48];
  std::snprintf(name, sizeof name, "snapshot_%03zu.png", index);
  return name;
}

struct OverviewFlags {
  std::string from = "auto";
  std::vector<double> at_s;
  double tube_radius_mm = 0.0;
  std::string range;
  double wall_opacity = OverviewStyle{}.opacity_grazing;
};

// "LO,HI" with LO < HI, or an empty optional for "".
std::optional<std::pair<double, double>> parse_range(const std::string& text) {
  if (text.empty()) return std::nullopt;
  const std::size_t comma = text.find(',');
  try {
    std::size_t n1 = 0, n2 = 0;
    const std::string a = text.substr(0, comma), b = comma == std::string::npos ? "" : text.substr(comma + 1);
    const double lo = std::stod(a, &n1), hi = std::stod(b, &n2);
    if (n1 == a.size() && n2 == b.size() && std::isfinite(lo) && std::isfinite(hi) && lo < hi)
      return std::make_pair(lo, hi);
  } catch (const std::exception&) {
  }
  throw cli::UsageError("--range: expected LO,HI with LO < HI, e.g. 0,12 (got \"" + text + "\")");
}

// The overview pictures: the centreline, or the chain at the --at times (side by side in one
// FILE.png, or one picture per time in a folder).
int run_overview(const SurfaceMesh& mesh, const Centreline& centreline, const ChainTrajectory* trajectory,
                 const ChainDesign* design, const DuctDeformation* deformation, const std::string& centreline_path,
                 const std::string& trajectory_path, const OverviewFlags& f, int width, int height, int threads,
                 const std::string& out_path, bool quiet) {
  const int strip = legend_strip_width(width);
  const int view_w = width - strip;
  if (view_w < 16) throw cli::UsageError("--size: an overview needs at least " + std::to_string(16 + strip) + " pixels of width");
  // "auto": the side showing the duct at its largest (the thinnest extent of its box along the line of sight).
  const ViewSide side = f.from == "auto" ? widest_view_side(scene_box(mesh, {})) : *parse_view_side(f.from);
  OverviewStyle style;
  const OverviewStyle defaults;
  style.opacity_grazing = f.wall_opacity;
  style.opacity_facing = f.wall_opacity * (defaults.opacity_facing / defaults.opacity_grazing);
  const auto range = parse_range(f.range);

  RgbImage picture;
  OverviewImage view_image;
  if (!trajectory) {
    // Framed on the duct; the tube radius (when automatic) depends on that framing's scale.
    const OrthoView first = fit_ortho_view(scene_box(mesh, {}), side, view_w, height);
    const double r = f.tube_radius_mm > 0.0 ? f.tube_radius_mm
                                            : default_centreline_tube_radius(centreline, first.mm_per_pixel);
    const std::vector<TubeSegment> tubes = centreline_tubes(centreline, r, centreline_path);
    if (tubes.empty()) fail(centreline_path, "branches", "the centreline has no segment to draw");
    const OrthoView view = fit_ortho_view(scene_box(mesh, tubes), side, view_w, height);
    ColourScale scale;
    scale.map = ColourMap::Viridis;
    const auto [lo, hi] = radius_range(centreline);
    scale.lo = range ? range->first : lo;
    scale.hi = range ? range->second : (hi > lo ? hi : lo + 1.0);
    render_overview(mesh, tubes, view, scale, style, view_image, threads, "overview");
    compose_with_legend(view_image.image, {scale, "radius (mm)", {}}, strip, picture);
    write_png(out_path, picture);
    cli::log_event("output", {{"kind", "overview"}, {"path", out_path}});
    if (!quiet) std::printf("endoproto-render: overview of %dx%d to %s\n", width, height, out_path.c_str());
    return 0;
  }

  const DuctEntryPose entry = duct_entry_pose(centreline, centreline_path);
  validate_trajectory(*trajectory, trajectory_path);
  std::vector<double> times = f.at_s;
  if (times.empty()) times.push_back(trajectory->time_s.back());
  std::vector<std::size_t> samples;
  for (double t : times) samples.push_back(nearest_sample(*trajectory, t, trajectory_path));
  // Framed on the duct alone (over the whole run when it moved), whatever the times asked for, so
  // that snapshots compare from one call or several; the part of the chain still behind the
  // entry, outside the duct, may fall outside the picture.
  const Eigen::AlignedBox3d box = deformation ? moving_duct_box(mesh, *deformation, *trajectory) : scene_box(mesh, {});
  ColourScale scale;
  scale.map = ColourMap::Plasma;
  const double fmax = max_contact_force(*trajectory);
  scale.lo = range ? range->first : 0.0;
  scale.hi = range ? range->second : (fmax > 0.0 ? fmax : 1.0);
  // FILE.png: every time in one picture, side by side; a folder: one picture per time.
  const bool single = file_extension(out_path) == ".png";
  const int panels = single ? static_cast<int>(samples.size()) : 1;
  const int panel_w = view_w / panels;
  if (panel_w < 16) throw cli::UsageError("--size: too narrow for " + std::to_string(panels) + " snapshots side by side");
  const OrthoView view = fit_ortho_view(box, side, panel_w, height);
  RgbImage panel_row;
  panel_row.width = panel_w * panels;
  panel_row.height = height;
  Legend legend{scale, "contact force (N)", {}};
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const std::vector<TubeSegment> tubes = chain_tubes(*trajectory, *design, entry, samples[i], trajectory_path);
    // The duct where it stood at that time (the chain is in the world frame).
    if (deformation)
      render_overview(moved_mesh(mesh, *deformation, wall_pose(*trajectory, samples[i])), tubes, view, scale, style,
                      view_image, threads, "overview");
    else
      render_overview(mesh, tubes, view, scale, style, view_image, threads, "overview");
    const int slot = single ? static_cast<int>(i) : 0;
    if (slot == 0) {
      panel_row.rgb.assign(3 * static_cast<std::size_t>(panel_row.width) * static_cast<std::size_t>(height), 255);
      legend.captions.clear();
    }
    for (int y = 0; y < height; ++y)
      std::copy_n(view_image.image.rgb.begin() + 3 * static_cast<std::ptrdiff_t>(y) * panel_w, 3 * panel_w,
                  panel_row.rgb.begin() + 3 * (static_cast<std::ptrdiff_t>(y) * panel_row.width + slot * panel_w));
    char caption[64];
    std::snprintf(caption, sizeof caption, "t = %.3f s", trajectory->time_s[samples[i]]);
    legend.captions.push_back({slot * panel_w, caption});
    if (single && i + 1 < samples.size()) continue;
    compose_with_legend(panel_row, legend, width - panel_row.width, picture);
    const std::string file = single ? out_path : (std::filesystem::path(out_path) / snapshot_file_name(i)).string();
    write_png(file, picture);
    cli::log_event("output", {{"kind", "snapshot"}, {"path", file}});
  }
  if (!quiet)
    std::printf("endoproto-render: %zu chain snapshot(s) of %dx%d to %s\n", samples.size(), width, height,
                out_path.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Virtual endoscope: ray-casts the duct's inner wall as the camera on the endoscope's head "
      "sees it, with a light at the head, flying along the centreline (from its source to the end "
      "of a branch) or following a simulated trajectory. Writes PNG frames into a folder or an "
      "MPEG-4 video. With --view overview: the duct seen from outside, its wall semi-transparent, with "
      "the centreline as tubes coloured by its radius, or with --trajectory the chain's links at the "
      "--at times coloured by their contact force, beside a colour bar (PNG). Points are LPS mm inside "
      "endoproto.",
      "endoproto-render"};
  cli::CommonFlags common;
  cli::add_common_flags(app, common);
  std::string mesh_path, centreline_path, trajectory_path, design_path, out_path, motion_path;
  std::string size = "640x480", light = "head", colour = "tissue", input_frame = "lps";
  double fov = 90.0, step = 0.5, smoothing = 3.0, fps = 25.0, light_range = 8.0;
  int branch = 0, every = 1, threads = 0;
  app.add_option("--mesh", mesh_path, "Duct wall mesh (.vtp .stl .ply .obj)")->required();
  app.add_option("--centreline", centreline_path,
                 "Centreline (.vtp .csv .json .mrk.json): the flight path, or with --trajectory the "
                 "duct entry that placed the chain")
      ->required();
  auto* traj_opt = app.add_option("--trajectory", trajectory_path,
                                  "Simulated chain trajectory (.csv of endoproto-simulate): the camera "
                                  "rides on the head link");
  auto* motion_opt = app.add_option(
      "--duct-motion", motion_path,
      "Duct-motion specification of the trajectory's run (endoproto-duct-motion JSON): its grid_sequence "
      "moves the wall (the trajectory's wall columns carry breathing, mm, and pulsation, without it)");
  auto* design_opt = app.add_option("--design", design_path,
                                    "Chain design (JSON) of the trajectory: link lengths and joint axes");
  app.add_option("--out", out_path,
                 "Output: a folder for frame_00000.png ... or a FILE.mp4 video; an overview: FILE.png (or a "
                 "folder of one picture per --at time)")
      ->required();
  app.add_option("--fov", fov, "Horizontal field of view, degrees")
      ->check(CLI::Range(1.0, 170.0))
      ->capture_default_str();
  app.add_option("--size", size, "Image size WIDTHxHEIGHT, pixels (an overview's includes its colour bar strip)")
      ->check(CLI::Validator(check_size, "WxH"))
      ->capture_default_str();
  app.add_option("--light", light, "Light: head = a point light at the camera (the only one)")
      ->check(CLI::IsMember({"head"}))
      ->capture_default_str();
  app.add_option("--light-range", light_range, "Distance at which the headlight's falloff halves, mm")
      ->check(CLI::Range(0.01, 1e6))
      ->capture_default_str();
  app.add_option("--colour", colour, "tissue: pink wall; depth: warm near, blue far")
      ->check(CLI::IsMember({"tissue", "depth"}))
      ->capture_default_str();
  app.add_option("--input-frame", input_frame,
                 "Frame of the mesh and centreline coordinates when the file carries no frame tag "
                 "(VMTK and most vascular tools write RAS)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  auto* step_opt = app.add_option("--step", step, "Centreline flight: arc length between frames, mm")
                       ->check(CLI::Range(1e-3, 1e4))
                       ->capture_default_str();
  auto* branch_opt = app.add_option("--branch", branch, "Centreline flight: fly to the far end of this branch")
                         ->check(CLI::NonNegativeNumber)
                         ->capture_default_str();
  auto* smooth_opt =
      app.add_option("--smooth", smoothing, "Centreline flight: half-width of the view direction's chord, mm")
          ->check(CLI::Range(0.0, 1e3))
          ->capture_default_str();
  auto* every_opt = app.add_option("--every", every, "Trajectory: render every N-th sample")
                        ->check(CLI::PositiveNumber)
                        ->capture_default_str();
  app.add_option("--fps", fps, "Video frame rate, frames per second")
      ->check(CLI::Range(0.1, 1000.0))
      ->capture_default_str();
  app.add_option("--threads", threads, "Rendering threads (0: one per core)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  std::string view = "endoscope";
  OverviewFlags ov;
  app.add_option("--view", view,
                 "endoscope: frames from the head's camera; overview: one picture of the duct from outside "
                 "(semi-transparent wall) with the centreline coloured by radius, or with --trajectory the "
                 "chain at the --at times coloured by contact force, each with a colour bar")
      ->check(CLI::IsMember({"endoscope", "overview"}))
      ->capture_default_str();
  auto* from_opt = app.add_option("--from", ov.from,
                                  "Overview: where the viewer stands (orthographic view; superior up, or "
                                  "anterior up from superior/inferior); auto: along the duct's thinnest extent")
                       ->check(CLI::IsMember({"auto", "anterior", "posterior", "left", "right", "superior", "inferior"}))
                       ->capture_default_str();
  auto* at_opt = app.add_option("--at", ov.at_s,
                                "Overview of a trajectory: times of the snapshots, s, comma-separated or repeated "
                                "(each the nearest sample, the last after the end); default: the last sample. --out FILE.png: every time in "
                                "one picture, side by side; --out FOLDER (several times): snapshot_000.png, "
                                "snapshot_001.png, ... in this order. The framing does not depend on the times")
                     ->delimiter(',');
  auto* tube_opt = app.add_option("--tube-radius", ov.tube_radius_mm,
                                  "Overview: radius of the centreline tubes drawn, mm (0: a fifth of the median "
                                  "lumen radius, at least 1.5 pixels)")
                       ->check(CLI::Range(0.0, 1e3))
                       ->capture_default_str();
  auto* range_opt = app.add_option("--range", ov.range,
                                   "Overview: colour scale LO,HI (radius mm, or force N); default: the "
                                   "centreline's radius range, or 0 to the trajectory's largest link force");
  auto* opacity_opt = app.add_option("--wall-opacity", ov.wall_opacity,
                                     "Overview: opacity of the wall at its outline (0 cuts it away); where it "
                                     "faces the viewer it is a fifth of this")
                          ->check(CLI::Range(0.0, 1.0))
                          ->capture_default_str();
  traj_opt->needs(design_opt);
  design_opt->needs(traj_opt);
  for (CLI::Option* o : {step_opt, branch_opt, smooth_opt}) o->excludes(traj_opt);
  every_opt->needs(traj_opt);
  motion_opt->needs(traj_opt);

  return cli::run(app, argc, argv, [&] {
    const bool overview = view == "overview";
    for (const char* name : {"--fov", "--step", "--branch", "--smooth", "--every", "--fps", "--light",
                             "--light-range", "--colour"})
      if (overview && app.count(name) > 0)
        throw cli::UsageError(std::string(name) + " is a flag of the endoscope view, not of --view overview");
    for (CLI::Option* o : {from_opt, at_opt, tube_opt, range_opt, opacity_opt})
      if (!overview && o->count() > 0) throw cli::UsageError(o->get_name() + " needs --view overview");
    if (overview && at_opt->count() > 0 && trajectory_path.empty())
      throw cli::UsageError("--at needs --trajectory");
    if (overview && file_extension(out_path) != ".png" && (trajectory_path.empty() || ov.at_s.size() <= 1))
      throw cli::UsageError("--out: an overview picture is a .png file (a folder only for several --at times)");
    if (overview && !trajectory_path.empty() && tube_opt->count() > 0)
      throw cli::UsageError("--tube-radius draws the centreline, not a trajectory's chain");
    const Frame frame = *parse_frame(input_frame);
    MeshReadOptions mesh_options;
    mesh_options.file_frame = frame;
    const SurfaceMesh mesh = read_mesh(mesh_path, mesh_options);
    CentrelineReadOptions cl_options;
    cl_options.file_frame = frame;
    const Centreline centreline = read_centreline(centreline_path, cl_options);
    std::optional<ChainTrajectory> trajectory;
    std::optional<DuctMotion> motion;
    std::optional<DuctDeformation> deformation;
    if (!trajectory_path.empty()) {
      trajectory = read_trajectory_csv(trajectory_path);
      if (!motion_path.empty()) {
        motion = read_duct_motion(motion_path);
        if (!trajectory->moving_wall())
          fail(trajectory_path, "wall_dx_mm",
               "no wall columns: the run was not in a moving duct, yet --duct-motion " + motion_path + " is given");
      }
      // The wall as it moved: its vertices deform under a pulsation or a grid sequence; a rigid
      // offset alone moves the camera (the overview: the mesh) instead.
      if (trajectory->moving_wall()) deformation.emplace(mesh, centreline, motion ? &*motion : nullptr, centreline_path);
    }

    if (overview) {
      std::smatch m;
      std::regex_match(size, m, kSizePattern);
      std::optional<ChainDesign> design;
      if (!trajectory_path.empty()) design = read_chain_design(design_path);
      return run_overview(mesh, centreline, trajectory ? &*trajectory : nullptr, design ? &*design : nullptr,
                          deformation ? &*deformation : nullptr, centreline_path, trajectory_path, ov,
                          std::stoi(m[1]), std::stoi(m[2]), threads, out_path, common.quiet);
    }

    std::vector<Camera> cameras;
    std::vector<WallPose> walls;  // per camera, for a moving duct
    bool deforms = false;
    if (trajectory) {
      const ChainDesign design = read_chain_design(design_path);
      const DuctEntryPose entry = duct_entry_pose(centreline, centreline_path);
      cameras = head_cameras(*trajectory, design, entry, fov, every, trajectory_path);
      if (deformation) {
        // A rigid offset o: the camera at p in the duct displaced by o sees what the camera at
        // p - o sees in the still duct, exactly (the mesh stays where the ray casting was built).
        for (std::size_t i = 0; i < cameras.size(); ++i) {
          walls.push_back(wall_pose(*trajectory, i * static_cast<std::size_t>(every)));
          cameras[i].position_mm -= walls.back().offset_mm;
          deforms = deforms || deformation->deforms(walls.back());
        }
      }
    } else {
      FlythroughOptions f;
      f.branch = branch;
      f.step_mm = step;
      f.smoothing_mm = smoothing;
      f.fov_deg = fov;
      cameras = flythrough_cameras(centreline, f, centreline_path);
    }

    std::smatch m;
    std::regex_match(size, m, kSizePattern);
    const int width = std::stoi(m[1]), height = std::stoi(m[2]);
    RendererOptions ro;
    ro.threads = threads;
    ro.deformable = deforms;
    Renderer renderer(mesh, ro, mesh_path);
    Headlight headlight;
    headlight.reference_mm = light_range;
    headlight.colouring = colour == "depth" ? Colouring::Depth : Colouring::Tissue;

    // A camera outside the duct still renders (the outer wall), but is most likely a frame or
    // entry mistake: say so once.
    std::size_t outside = 0, first_outside = 0;
    for (std::size_t i = 0; i < cameras.size(); ++i)
      if (!renderer.contains(cameras[i].position_mm) && outside++ == 0) first_outside = i;
    if (outside > 0) {
      const Eigen::Vector3d& p = cameras[first_outside].position_mm;
      std::fprintf(stderr,
                   "endoproto-render: warning: the camera lies outside the mesh in %zu of %zu frames "
                   "(first: frame %zu at %.2f, %.2f, %.2f LPS mm); check --input-frame, or the mesh "
                   "has open ends\n",
                   outside, cameras.size(), first_outside, p.x(), p.y(), p.z());
    }

    cli::StepProgress progress("render", common);
    const std::size_t frames = cameras.size();
    FrameOutputOptions fo;
    fo.fps = fps;
    double render_s = 0.0, refit_s = 0.0;
    long long rays = 0, hits = 0;
    std::size_t refits = 0;
    std::vector<Eigen::Vector3d> moved;
    std::optional<WallPose> shown;  // the pose the renderer's vertices stand at
    const auto t0 = Clock::now();
    progress("frames", 0.0);
    write_frames(out_path, cameras.size(), fo, [&](std::size_t i, RgbImage& image) {
      if (deforms && (!shown || shown->radius_scale != walls[i].radius_scale || shown->time_s != walls[i].time_s)) {
        deformation->vertices(walls[i], moved);
        refit_s += renderer.set_vertices(moved);
        ++refits;
        shown = walls[i];
      }
      const auto r0 = Clock::now();
      const RenderStats s = renderer.render(cameras[i], width, height, headlight, image);
      render_s += std::chrono::duration<double>(Clock::now() - r0).count();
      rays += s.rays;
      hits += s.hits;
      progress("frames", double(i + 1) / double(frames), std::to_string(i + 1) + "/" + std::to_string(frames) + " frames");
    });
    const double total_s = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!common.quiet)
      std::printf("endoproto-render: %zu frames of %dx%d to %s: %.1f frames/s rendering, %.1f frames/s "
                  "with output; %.2f%% of rays hit the wall\n",
                  cameras.size(), width, height, out_path.c_str(), cameras.size() / std::max(render_s, 1e-9),
                  cameras.size() / std::max(total_s, 1e-9), rays ? 100.0 * static_cast<double>(hits) / rays : 0.0);
    if (refits > 0) {
      cli::log_event("refit", {{"frames", refits}, {"ms_per_frame", 1e3 * refit_s / refits}});
      if (!common.quiet)
        std::printf("endoproto-render: the moving wall refitted %zu times, %.2f ms each\n", refits, 1e3 * refit_s / refits);
    }
    return 0;
  });
}
