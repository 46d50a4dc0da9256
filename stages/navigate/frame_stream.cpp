#include "stages/navigate/frame_stream.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cstdio>

#include "stages/navigate/frame_message.hpp"

namespace endoproto::navigate {
namespace {

using Clock = std::chrono::steady_clock;

std::string encode_jpeg(const render::RgbImage& image, int quality, cv::Mat& bgr, std::vector<uchar>& jpeg) {
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality});
  return std::string(jpeg.begin(), jpeg.end());
}

render::RendererOptions renderer_options(const FrameStreamOptions& o) {
  render::RendererOptions r;
  r.threads = o.render_threads;
  return r;
}

}  // namespace

render::Camera snapshot_camera(const nav::Snapshot& s, double fov_deg) {
  return render::make_camera(s.head_tip_mm - s.wall_offset_mm, s.head_axes.col(2), s.head_axes.col(1), fov_deg,
                             "head camera");
}

FrameStream::FrameStream(const SurfaceMesh& mesh, const RealtimeSession& source, Sink sink, Wanted wanted,
                         const FrameStreamOptions& options, std::string_view where)
    : renderer_(mesh, renderer_options(options), where), source_(source), sink_(std::move(sink)),
      wanted_(std::move(wanted)), options_(options) {
  render::validate_image_size(options.width, options.height, "--frame-size");
  render::validate_headlight(options.light, "light");
  thread_ = std::thread([this] { run(); });
}

FrameStream::~FrameStream() { stop(); }

void FrameStream::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

double FrameStream::mean_frame_cost_s() const {
  const long long n = frames_;
  return n > 0 ? cost_s_ / static_cast<double>(n) : 0.0;
}

void FrameStream::run() {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options_.max_fps));
  render::RgbImage image;
  cv::Mat bgr;
  std::vector<uchar> jpeg;
  long long version = -1;
  std::uint32_t frame = 0;
  Clock::time_point next = Clock::now();
  std::uint64_t shown_seq = 0;
  while (!stop_) {
    // The next frame at the period, or at once when a new command has been applied (the
    // latency from a key press to its frame is what a user feels).
    while (!stop_ && Clock::now() < next && source_.latest()->snapshot.last_seq == shown_seq)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const Demand demand = wanted_();
    if (demand == Demand::None) {
      next = Clock::now() + period;
      version = -1;  // the first client gets a frame at once
      continue;
    }
    if (demand == Demand::Busy) {  // look again soon: a client's ack makes it ready
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    // A new state, or a frame at least every half second so that a newcomer sees something.
    const std::shared_ptr<const PublishedState> s = source_.wait_newer(version, 0.5);
    if (stop_) break;
    shown_seq = s->snapshot.last_seq;
    const Clock::time_point start = Clock::now();
    next = start + period;
    version = s->version;
    try {
      renderer_.render(snapshot_camera(s->snapshot, options_.fov_deg), options_.width, options_.height,
                       options_.light, image);
    } catch (const std::exception& e) {  // a degenerate pose after a divergence: keep the last frame
      std::fprintf(stderr, "endoproto-navigate: head camera: %s\n", e.what());
      continue;
    }
    FrameHeader h;
    h.frame = frame++;
    h.last_seq = s->snapshot.last_seq;
    h.width = static_cast<std::uint16_t>(options_.width);
    h.height = static_cast<std::uint16_t>(options_.height);
    h.sim_time_s = s->snapshot.time_s;
    sink_(std::make_shared<const std::string>(frame_message(h, encode_jpeg(image, options_.jpeg_quality, bgr, jpeg))));
    cost_s_ = cost_s_ + std::chrono::duration<double>(Clock::now() - start).count();
    ++frames_;
  }
}

}  // namespace endoproto::navigate
