// The head camera, live: a thread that renders what the chain's head sees (stages/render Renderer
// under its Headlight, over the duct's wall mesh) from the latest published state of a
// RealtimeSession, encodes it as JPEG (OpenCV) in a frame message (frame_message.hpp) and hands
// it to a sink (the server), at most max_fps frames a second and only when the state changed, but
// at once (within a millisecond) when a new command has been applied.
// The camera is the snapshot's head pose (render::head_pose's: at the head's distal face, looking
// along its z axis, up its y axis), shifted by -wall_offset_mm in a moving duct: the mesh is the
// duct as imaged, so the camera moves against the wall instead of the wall with it.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "formats/mesh.hpp"
#include "stages/navigate/realtime_session.hpp"
#include "stages/render/camera.hpp"
#include "stages/render/headlight.hpp"
#include "stages/render/renderer.hpp"

namespace endoproto::navigate {

struct FrameStreamOptions {
  int width = 640, height = 480;  // pixels
  double fov_deg = 100.0;         // horizontal
  double max_fps = 60.0;
  int jpeg_quality = 80;          // OpenCV IMWRITE_JPEG_QUALITY, 0..100
  int render_threads = 0;         // RendererOptions::threads
  render::Headlight light;
};

// The camera of a snapshot (see above); throws FormatError when the pose is degenerate.
render::Camera snapshot_camera(const nav::Snapshot& s, double fov_deg);

class FrameStream {
 public:
  using Sink = std::function<void(std::shared_ptr<const std::string>)>;
  // Who wants frames now: nobody (no client), nobody yet (every client still has frames to draw:
  // a frame rendered now would be dropped), or a client ready for one. Only then is one rendered.
  enum class Demand { None, Busy, Ready };
  using Wanted = std::function<Demand()>;
  // Builds the renderer over `mesh` (FormatError naming `where` for an unusable mesh or option)
  // and starts the thread.
  FrameStream(const SurfaceMesh& mesh, const RealtimeSession& source, Sink sink, Wanted wanted,
              const FrameStreamOptions& options, std::string_view where = "mesh");
  ~FrameStream();  // stop()
  FrameStream(const FrameStream&) = delete;
  FrameStream& operator=(const FrameStream&) = delete;

  void stop();
  long long frames() const { return frames_; }
  double mean_frame_cost_s() const;  // render + encode, per frame

 private:
  void run();

  render::Renderer renderer_;
  const RealtimeSession& source_;
  Sink sink_;
  Wanted wanted_;
  FrameStreamOptions options_;
  std::atomic<bool> stop_{false};
  std::atomic<long long> frames_{0};
  std::atomic<double> cost_s_{0.0};
  std::thread thread_;
};

}  // namespace endoproto::navigate
