// endoproto-navigate: drive the simulated endoscope live from a web browser. Reads the duct (grid,
// centreline, wall mesh) and the design as endoproto-simulate and endoproto-render do, keeps a
// navigation session on the wall clock (realtime_session.hpp), renders its head camera
// (frame_stream.hpp) and serves the page, the state and the frames (server.hpp) until SIGINT or
// SIGTERM; with --record DIR the session is recorded as it goes (recorder.hpp) and finished on
// the way out. Follows stages/common/cli_main.hpp: usage errors exit 2, failures one line, exit 1.
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <pthread.h>
#include <unistd.h>
#include <regex>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/duct_motion.hpp"
#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/common/points_arg.hpp"
#include "stages/navigate/frame_stream.hpp"
#include "stages/navigate/mesh_message.hpp"
#include "stages/navigate/messages.hpp"
#include "stages/navigate/navigation_backend.hpp"
#include "stages/navigate/realtime_session.hpp"
#include "stages/navigate/recorder.hpp"
#include "stages/navigate/server.hpp"
#include "stages/navigate/state_message.hpp"

using namespace endoproto;
using namespace endoproto::navigate;

namespace {

const std::regex kSizePattern("([0-9]{1,5})x([0-9]{1,5})");

// SIGINT and SIGTERM are blocked in every thread and taken by sigwait in main, so no handler
// runs inside the server's or the simulation's code.
sigset_t stop_signals() {
  sigset_t s;
  sigemptyset(&s);
  sigaddset(&s, SIGINT);
  sigaddset(&s, SIGTERM);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Drive a simulated endoscope live from a web browser: push and pull, pause, reset, choose the "
      "controller or bend the head by hand, and see the head camera (ray cast under its headlight), the duct and "
      "the chain in 3D, the contact forces and the SMA energy. Serves one page on a local port until SIGINT or "
      "SIGTERM; with --record DIR the session is written as it goes (endoproto-simulate --replay replays it).",
      "endoproto-navigate"};
  std::string grid_path, centreline_path, mesh_path, design_path, motion_path, target, record_dir;
  std::string listen = "127.0.0.1", frame_size = "640x480", input_frame = "lps";
  std::optional<double> target_radius;
  int port = 8080, render_threads = 0, jpeg_quality = 80;
  double fov = 100.0, max_fps = 60.0;
  nav::SessionOptions so;
  app.add_option("--grid", grid_path, "Signed distance grid (.mha .mhd .nrrd .nhdr), mm, negative in the lumen")->required();
  app.add_option("--centreline", centreline_path, "Centreline of the duct (.vtp .csv .json .mrk.json)")->required();
  app.add_option("--mesh", mesh_path, "Duct wall mesh (.vtp .stl .ply .obj), for the head camera and the 3D view")->required();
  app.add_option("--design", design_path, "Chain design (endoproto-chain-design JSON)")->required();
  app.add_option("--input-frame", input_frame, "Frame of the mesh and centreline files when they record none (VMTK writes RAS)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))->capture_default_str();
  app.add_option("--duct-motion", motion_path,
                 "Duct motion (endoproto-duct-motion JSON, as endoproto-simulate takes it); default: the duct stands still");
  auto* target_opt = app.add_option("--target", target, std::string("Target point in the lumen, ") +
                                                            cli::kPointForms + ": its distance is shown, follow plans to it");
  app.add_option("--target-radius", target_radius, "With --target: reached within this distance, mm (default 2)")
      ->needs(target_opt);
  app.add_option("--port", port, "TCP port; 0 picks a free one (the URL is printed on stdout)")
      ->check(CLI::Range(0, 65535))->capture_default_str();
  app.add_option("--listen", listen, "Address to listen on (127.0.0.1: this machine only; 0.0.0.0 opens it to the network)")
      ->capture_default_str();
  app.add_option("--record", record_dir,
                 "Record the session into this new folder as it goes: commands.jsonl (the log), design.json, "
                 "trajectory.csv and .vtp");
  app.add_option("--frame-size", frame_size, "Head camera frames, WIDTHxHEIGHT pixels")->capture_default_str();
  app.add_option("--fov", fov, "Head camera's horizontal field of view, degrees")->check(CLI::Range(1.0, 179.0))
      ->capture_default_str();
  app.add_option("--max-fps", max_fps, "Most head camera frames per second")->check(CLI::Range(1.0, 240.0))->capture_default_str();
  app.add_option("--jpeg-quality", jpeg_quality, "JPEG quality of the frames, 1..100")->check(CLI::Range(1, 100))
      ->capture_default_str();
  app.add_option("--render-threads", render_threads, "Threads of the head camera's renderer (0: one per core)")
      ->check(CLI::Range(0, 256))->capture_default_str();
  app.add_option("--max-speed", so.max_speed_mm_s, "Largest push or pull speed a client may ask, mm/s")
      ->check(CLI::Range(0.1, 1000.0))->capture_default_str();
  app.add_option("--warn-force", so.warn_force_N, "Contact warning when one link's contact force exceeds this, N")
      ->check(CLI::PositiveNumber)->capture_default_str();
  cli::CommonFlags common;
  cli::add_common_flags(app, common);

  return cli::run(app, argc, argv, [&]() -> int {
    std::smatch m;
    if (!std::regex_match(frame_size, m, kSizePattern))
      throw cli::UsageError("--frame-size: expected WIDTHxHEIGHT, e.g. 640x480");
    FrameStreamOptions fo;
    fo.width = std::stoi(m[1]);
    fo.height = std::stoi(m[2]);
    if (fo.width < 16 || fo.height < 16 || fo.width > 4096 || fo.height > 4096)
      throw cli::UsageError("--frame-size: each side must be between 16 and 4096 pixels");
    fo.fov_deg = fov;
    fo.max_fps = max_fps;
    fo.jpeg_quality = jpeg_quality;
    fo.render_threads = render_threads;
    if (target_radius && (!std::isfinite(*target_radius) || !(*target_radius > 0.0)))
      throw cli::UsageError("--target-radius: must be a finite positive distance in mm");

    const Frame frame = *parse_frame(input_frame);
    const DistanceGrid grid = read_distance_grid(grid_path);
    CentrelineReadOptions co;
    co.file_frame = frame;
    const Centreline centreline = read_centreline(centreline_path, co);
    MeshReadOptions mo;
    mo.file_frame = frame;
    const SurfaceMesh mesh = read_mesh(mesh_path, mo);
    std::optional<DuctMotion> motion;
    if (!motion_path.empty()) motion = read_duct_motion(motion_path);

    nav::SessionInputs in;
    in.grid = &grid;
    in.centreline = &centreline;
    in.design = read_chain_design(design_path);
    in.motion = motion ? &*motion : nullptr;
    if (!target.empty()) in.target_mm = cli::parse_point("--target", target);
    if (target_radius) in.target_radius_mm = *target_radius;
    in.where = centreline_path;
    nav::Session session(in, so);

    std::optional<nav::Recorder> recorder;
    if (!record_dir.empty()) {
      NavigationSettings settings;
      settings.grid = grid_path;
      settings.centreline = centreline_path;
      settings.design_path = design_path;
      settings.centreline_frame = input_frame;
      if (!motion_path.empty()) settings.duct_motion = motion_path;
      recorder.emplace(record_dir, settings, session);
    }

    // Every thread started from here on inherits the blocked signals.
    const sigset_t signals = stop_signals();
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);

    // A failure of the simulation thread (the recording cannot be written) ends the program as
    // a signal would, with exit 1.
    RealtimeSession live(session, [] { kill(getpid(), SIGTERM); });
    NavigationBackend backend(live, nav::session_limits(so), info_message(session, fo.width, fo.height),
                              mesh_message(mesh));
    ServerOptions sopt;
    sopt.listen = listen;
    sopt.port = static_cast<std::uint16_t>(port);
    sopt.max_message_bytes = nav::kMaxMessageBytes;
    std::optional<Server> server;
    try {
      server.emplace(backend, sopt);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    } catch (const std::runtime_error& e) {
      fail("--listen, --port", "address", e.what());
    }
    FrameStream frames(mesh, live, [&](std::shared_ptr<const std::string> f) {
      backend.count_frame();
      server->publish_frame(std::move(f));
    }, [&] {
      if (server->client_count() == 0) return FrameStream::Demand::None;
      return server->ready_client_count() > 0 ? FrameStream::Demand::Ready : FrameStream::Demand::Busy;
    }, fo, mesh_path);
    server->start();
    std::printf("endoproto-navigate: open http://%s:%u/\n", listen == "0.0.0.0" ? "127.0.0.1" : listen.c_str(),
                static_cast<unsigned>(server->port()));
    std::fflush(stdout);

    int signal = 0;
    sigwait(&signals, &signal);
    std::fprintf(stderr, "endoproto-navigate: %s: stopping\n", signal == SIGINT ? "SIGINT" : "SIGTERM");
    frames.stop();
    server->stop();
    live.stop();
    if (const std::string f = live.failure(); !f.empty()) fail("session", "simulation", f);
    if (recorder) {
      recorder->finish();
      std::fprintf(stderr, "endoproto-navigate: session recorded in %s\n", record_dir.c_str());
    }
    const ServerCounters c = server->counters();
    std::fprintf(stderr, "endoproto-navigate: %lld frames rendered (%.1f ms each), %lld sent, %lld dropped; %lld clients\n",
                 frames.frames(), frames.mean_frame_cost_s() * 1e3, c.frames_sent, c.frames_dropped, c.connections);
    return 0;
  });
}
