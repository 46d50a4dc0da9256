// endoproto-render-bench: frames per second of the virtual endoscope on one mesh and flight, from
// one run: the optimised renderer (ray packets, tiles over a thread pool) at 1 and N threads,
// single rays on the same tiles, the plain per-pixel rtcIntersect1 loop on one thread (the naive
// baseline), and the optimised renderer followed by PNG encoding and by encoding plus writing.
// Used by scripts/bench-render.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <functional>
#include <string>
#include <unistd.h>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/render/camera_path.hpp"
#include "stages/render/frame_output.hpp"
#include "stages/render/renderer.hpp"

namespace {

using namespace endoproto;
using namespace endoproto::render;
using Clock = std::chrono::steady_clock;

struct Figure {
  double fps = 0.0;
  long long frames = 0;
  double cpu_ms_per_frame = 0.0;  // CPU time of all threads: shows what a loaded machine hides
};

double process_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Runs whole passes over the flight until at least min_seconds have passed (one pass at least),
// after one warm-up frame.
Figure measure(std::size_t cameras, double min_seconds, const std::function<void(std::size_t)>& frame) {
  frame(0);
  Figure f;
  const auto t0 = Clock::now();
  const double c0 = process_cpu_s();
  double elapsed = 0.0;
  do {
    for (std::size_t i = 0; i < cameras; ++i) frame(i);
    f.frames += static_cast<long long>(cameras);
    elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
  } while (elapsed < min_seconds);
  f.fps = static_cast<double>(f.frames) / elapsed;
  f.cpu_ms_per_frame = 1e3 * (process_cpu_s() - c0) / static_cast<double>(f.frames);
  return f;
}

// The machine's 1-minute load average, "?" where unknown: frames per second on a shared machine
// mean little without it (CPU ms per frame do not depend on it).
std::string load_average() {
  double load[1] = {0.0};
  if (::getloadavg(load, 1) != 1) return "?";
  char text[32];
  std::snprintf(text, sizeof text, "%.2f", load[0]);
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Frames per second of endoproto-render's ray casting on one mesh and centreline flight.",
               "endoproto-render-bench"};
  cli::CommonFlags common;
  cli::add_common_flags(app, common);
  std::string mesh_path, centreline_path, input_frame = "lps", work;
  int threads = 2;
  double seconds = 2.0, step = 0.5;
  app.add_option("--mesh", mesh_path, "Mesh")->required();
  app.add_option("--centreline", centreline_path, "Centreline: the flight from its source to the end of --branch")->required();
  app.add_option("--input-frame", input_frame, "Frame of untagged files")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))
      ->capture_default_str();
  int width = 640, height = 480;
  app.add_option("--image-width", width, "Image width, pixels")->check(CLI::Range(1, 8192))->capture_default_str();
  app.add_option("--image-height", height, "Image height, pixels")->check(CLI::Range(1, 8192))->capture_default_str();
  app.add_option("--threads", threads, "Threads of the optimised renderer")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--seconds", seconds, "Least time per figure, s")->check(CLI::Range(0.0, 600.0))->capture_default_str();
  app.add_option("--step", step, "Arc length between frames, mm")->check(CLI::Range(1e-3, 1e3))->capture_default_str();
  app.add_option("--work", work, "Folder for the written PNG frames (default: a temporary one)");
  int branch = -1;
  app.add_option("--branch", branch, "Fly to the far end of this branch (-1: the longest flight from the source)")
      ->check(CLI::Range(-1, 1000000))
      ->capture_default_str();

  return cli::run(app, argc, argv, [&] {
    const Frame frame = *parse_frame(input_frame);
    MeshReadOptions mo;
    mo.file_frame = frame;
    const SurfaceMesh mesh = read_mesh(mesh_path, mo);
    CentrelineReadOptions co;
    co.file_frame = frame;
    const Centreline cl = read_centreline(centreline_path, co);
    FlythroughOptions fo;
    fo.step_mm = step;
    if (branch < 0) {
      // An extracted tree's branch 0 may be a short stub: the longest flight shows the duct.
      double longest = -1.0;
      for (int b = 0; b < static_cast<int>(cl.branches.size()); ++b) {
        const std::vector<Eigen::Vector3d> path = source_to_branch_end(cl, b, centreline_path);
        double len = 0.0;
        for (std::size_t i = 1; i < path.size(); ++i) len += (path[i] - path[i - 1]).norm();
        if (len > longest) {
          longest = len;
          branch = b;
        }
      }
    }
    fo.branch = branch;
    const std::vector<Camera> cams = flythrough_cameras(cl, fo, centreline_path);
    const Headlight light;

    const auto b0 = Clock::now();
    RendererOptions ro;
    ro.threads = threads;
    Renderer fast(mesh, ro, mesh_path);
    const double build_s = std::chrono::duration<double>(Clock::now() - b0).count();
    ro.threads = 1;
    Renderer fast1(mesh, ro, mesh_path);
    ro.threads = threads;
    ro.packet_size = 8;
    Renderer packet8(mesh, ro, mesh_path);
    ro.packet_size = 1;
    Renderer single(mesh, ro, mesh_path);

    std::printf("mesh: %zu vertices, %zu triangles (scene built in %.3f s)\n", fast.vertex_count(),
                fast.triangle_count(), build_s);
    std::printf("flight: %zu frames to the end of branch %d every %.2f mm, %dx%d pixels, %ld core(s), load "
                "average %s\n",
                cams.size(), branch, step, width, height, ::sysconf(_SC_NPROCESSORS_ONLN), load_average().c_str());

    RgbImage image, reference;
    long long hits = 0, rays = 0;
    const Figure f_fast = measure(cams.size(), seconds, [&](std::size_t i) {
      const RenderStats s = fast.render(cams[i], width, height, light, image);
      hits += s.hits;
      rays += s.rays;
    });
    const Figure f_fast1 = measure(cams.size(), seconds, [&](std::size_t i) { fast1.render(cams[i], width, height, light, image); });
    const Figure f_p8 = measure(cams.size(), seconds, [&](std::size_t i) { packet8.render(cams[i], width, height, light, image); });
    const Figure f_single = measure(cams.size(), seconds, [&](std::size_t i) { single.render(cams[i], width, height, light, image); });
    const Figure f_naive = measure(cams.size(), seconds, [&](std::size_t i) {
      fast1.render_single_rays(cams[i], width, height, light, image);
    });

    // Agreement of the optimised image with the plain loop's, over the whole flight.
    long long differing = 0, total = 0;
    for (const Camera& c : cams) {
      fast.render(c, width, height, light, image);
      fast1.render_single_rays(c, width, height, light, reference);
      for (std::size_t p = 0; p < image.rgb.size(); p += 3) {
        ++total;
        if (image.rgb[p] != reference.rgb[p] || image.rgb[p + 1] != reference.rgb[p + 1] ||
            image.rgb[p + 2] != reference.rgb[p + 2])
          ++differing;
      }
    }

    cv::Mat bgr;
    std::vector<uchar> bytes;
    const std::vector<int> params{cv::IMWRITE_PNG_COMPRESSION, 1};
    std::size_t png_bytes = 0;
    const Figure f_png = measure(cams.size(), seconds, [&](std::size_t i) {
      fast.render(cams[i], width, height, light, image);
      cv::cvtColor(cv::Mat(height, width, CV_8UC3, image.rgb.data()), bgr, cv::COLOR_RGB2BGR);
      cv::imencode(".png", bgr, bytes, params);
      png_bytes = bytes.size();
    });
    namespace fs = std::filesystem;
    const bool own_work = work.empty();
    const fs::path dir = own_work ? fs::temp_directory_path() / ("endoproto-render-bench-" + std::to_string(::getpid()))
                                  : fs::path(work);
    FrameOutputOptions out_options;
    const auto w0 = Clock::now();
    write_frames(dir, cams.size(), out_options,
                 [&](std::size_t i, RgbImage& img) { fast.render(cams[i], width, height, light, img); });
    const double write_s = std::chrono::duration<double>(Clock::now() - w0).count();
    if (own_work) fs::remove_all(dir);

    auto line = [](const char* what, const Figure& f) {
      std::printf("  %-46s %7.1f frames/s   %6.2f ms CPU per frame\n", what, f.fps, f.cpu_ms_per_frame);
    };
    const std::string n = std::to_string(threads);
    std::printf("(wall-clock frames/s; CPU ms per frame summed over threads)\n");
    line(("optimised: packets of 16, " + n + " threads").c_str(), f_fast);
    line("optimised: packets of 16, 1 thread", f_fast1);
    line(("packets of 8, " + n + " threads").c_str(), f_p8);
    line(("single rays on the same tiles, " + n + " threads").c_str(), f_single);
    line("naive baseline: per-pixel rtcIntersect1, 1 thread", f_naive);
    line(("optimised + PNG encoding (level 1), " + n + " thr").c_str(), f_png);
    std::printf("  rays: %.1f Mrays/s optimised, %.2f%% hit the wall; optimised / naive %.1fx wall, %.1fx CPU\n",
                f_fast.fps * width * height * 1e-6, rays ? 100.0 * static_cast<double>(hits) / static_cast<double>(rays) : 0.0,
                f_fast.fps / f_naive.fps, f_naive.cpu_ms_per_frame / f_fast.cpu_ms_per_frame);
    std::printf("  PNG frames: %.0f kB each\n", png_bytes / 1024.0);
    std::printf("  optimised + PNG encoding + atomic write of %zu files: %.1f frames/s\n", cams.size(),
                static_cast<double>(cams.size()) / write_s);
    std::printf("  optimised vs naive images: %lld of %lld pixels differ\n", differing, total);
    return 0;
  });
}
