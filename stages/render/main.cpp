// endoproto-render: what the endoscope's head sees, ray-cast from the duct's wall mesh under a
// headlight, along the centreline or along a simulated trajectory; PNG frames or an MP4 video.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <regex>
#include <string>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/trajectory_io.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/render/camera_path.hpp"
#include "stages/render/frame_output.hpp"
#include "stages/render/head_camera.hpp"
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

class Progress {
 public:
  Progress(bool show, std::size_t total) : show_(show), total_(total) {}
  void update(std::size_t done) {
    if (!show_) return;
    const auto now = Clock::now();
    if (done < total_ && std::chrono::duration<double>(now - last_).count() < 0.1) return;
    last_ = now;
    const int width = 30;
    const int filled = total_ ? static_cast<int>(width * done / total_) : width;
    std::fprintf(stderr, "\rendoproto-render: [%-*s] %zu/%zu frames", width,
                 std::string(static_cast<std::size_t>(filled), '#').c_str(), done, total_);
    if (done >= total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool show_;
  std::size_t total_;
  Clock::time_point last_{};
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Virtual endoscope: ray-casts the duct's inner wall as the camera on the endoscope's head "
      "sees it, with a light at the head, flying along the centreline (from its source to the end "
      "of a branch) or following a simulated trajectory. Writes PNG frames into a folder or an "
      "MPEG-4 video. Points are LPS mm inside endoproto.",
      "endoproto-render"};
  cli::CommonFlags common;
  cli::add_common_flags(app, common);
  std::string mesh_path, centreline_path, trajectory_path, design_path, out_path;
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
  auto* design_opt = app.add_option("--design", design_path,
                                    "Chain design (JSON) of the trajectory: link lengths and joint axes");
  app.add_option("--out", out_path, "Output: a folder for frame_00000.png ... or a FILE.mp4 video")->required();
  app.add_option("--fov", fov, "Horizontal field of view, degrees")
      ->check(CLI::Range(1.0, 170.0))
      ->capture_default_str();
  app.add_option("--size", size, "Image size WIDTHxHEIGHT, pixels")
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
  traj_opt->needs(design_opt);
  design_opt->needs(traj_opt);
  for (CLI::Option* o : {step_opt, branch_opt, smooth_opt}) o->excludes(traj_opt);
  every_opt->needs(traj_opt);

  return cli::run(app, argc, argv, [&] {
    const Frame frame = *parse_frame(input_frame);
    MeshReadOptions mesh_options;
    mesh_options.file_frame = frame;
    const SurfaceMesh mesh = read_mesh(mesh_path, mesh_options);
    CentrelineReadOptions cl_options;
    cl_options.file_frame = frame;
    const Centreline centreline = read_centreline(centreline_path, cl_options);

    std::vector<Camera> cameras;
    if (!trajectory_path.empty()) {
      const ChainDesign design = read_chain_design(design_path);
      const ChainTrajectory trajectory = read_trajectory_csv(trajectory_path);
      const DuctEntryPose entry = duct_entry_pose(centreline, centreline_path);
      cameras = head_cameras(trajectory, design, entry, fov, every, trajectory_path);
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

    Progress progress(cli::show_progress(common), cameras.size());
    FrameOutputOptions fo;
    fo.fps = fps;
    double render_s = 0.0;
    long long rays = 0, hits = 0;
    const auto t0 = Clock::now();
    write_frames(out_path, cameras.size(), fo, [&](std::size_t i, RgbImage& image) {
      const auto r0 = Clock::now();
      const RenderStats s = renderer.render(cameras[i], width, height, headlight, image);
      render_s += std::chrono::duration<double>(Clock::now() - r0).count();
      rays += s.rays;
      hits += s.hits;
      progress.update(i + 1);
    });
    const double total_s = std::chrono::duration<double>(Clock::now() - t0).count();
    if (!common.quiet)
      std::printf("endoproto-render: %zu frames of %dx%d to %s: %.1f frames/s rendering, %.1f frames/s "
                  "with output; %.2f%% of rays hit the wall\n",
                  cameras.size(), width, height, out_path.c_str(), cameras.size() / std::max(render_s, 1e-9),
                  cameras.size() / std::max(total_s, 1e-9), rays ? 100.0 * static_cast<double>(hits) / rays : 0.0);
    return 0;
  });
}
