#include "stages/render/frame_output.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <system_error>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto::render {

namespace fs = std::filesystem;

bool is_video_path(const fs::path& out) { return file_extension(out) == ".mp4"; }

std::string frame_file_name(std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%05zu.png", index);
  return name;
}

static void make_folder(const fs::path& dir, const std::string& where) {
  if (dir.empty()) return;
  std::error_code ec;
  const auto st = fs::status(dir, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) fail(where, "", "cannot create the folder " + dir.string() + ": a file of that name exists");
    return;
  }
  fs::create_directories(dir, ec);
  if (ec) fail(where, "", "cannot create the folder " + dir.string() + ": " + ec.message());
}

// OpenCV wants BGR; our images are RGB.
static cv::Mat to_bgr(const RgbImage& image, cv::Mat& bgr) {
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.rgb.data()));
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

// Index of a file named frame_<digits>.png, or -1.
static long long frame_index_of(const std::string& name) {
  const std::string head = "frame_", tail = ".png";
  if (name.size() <= head.size() + tail.size() || name.compare(0, head.size(), head) != 0 ||
      name.compare(name.size() - tail.size(), tail.size(), tail) != 0)
    return -1;
  const std::string digits = name.substr(head.size(), name.size() - head.size() - tail.size());
  if (digits.size() > 12) return -1;
  for (char ch : digits)
    if (ch < '0' || ch > '9') return -1;
  return std::stoll(digits);
}

static void write_png_folder(const fs::path& dir, std::size_t count, const FrameOutputOptions& o,
                             const std::function<void(std::size_t, RgbImage&)>& render_frame) {
  const std::string where = dir.string();
  make_folder(dir, where);
  RgbImage image;
  cv::Mat bgr;
  std::vector<uchar> bytes;
  const std::vector<int> params{cv::IMWRITE_PNG_COMPRESSION, o.png_compression};
  for (std::size_t i = 0; i < count; ++i) {
    render_frame(i, image);
    const fs::path file = dir / frame_file_name(i);
    if (!cv::imencode(".png", to_bgr(image, bgr), bytes, params)) fail(file.string(), "", "PNG encoding failed");
    write_file_atomic(file, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
  }
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const long long k = frame_index_of(it->path().filename().string());
    if (k >= 0 && static_cast<std::size_t>(k) >= count) {
      std::error_code ignored;
      fs::remove(it->path(), ignored);
    }
  }
}

static void write_video(const fs::path& file, std::size_t count, const FrameOutputOptions& o,
                        const std::function<void(std::size_t, RgbImage&)>& render_frame) {
  const std::string where = file.string();
  if (!(o.fps > 0.0 && o.fps <= 1000.0)) fail(where, "fps", "must be in (0, 1000]");
  if (count == 0) fail(where, "", "no frames to write");
  make_folder(file.parent_path(), where);
  write_file_atomic_with(file, [&](const fs::path& tmp) {
    // The writer picks its container by the extension: the temporary keeps ".mp4".
    fs::path tmp_video = tmp;
    tmp_video += ".mp4";
    try {
      RgbImage image;
      cv::Mat bgr;
      render_frame(0, image);
      cv::VideoWriter writer(tmp_video.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), o.fps,
                             cv::Size(image.width, image.height));
      if (!writer.isOpened())
        fail(where, "", "cannot open an MPEG-4 (mp4v) video writer (OpenCV built without a video backend?)");
      const int width = image.width, height = image.height;
      for (std::size_t i = 0;;) {
        if (image.width != width || image.height != height) fail(where, "", "frames of different sizes");
        writer.write(to_bgr(image, bgr));
        if (++i == count) break;
        render_frame(i, image);
      }
      writer.release();
      std::error_code ec;
      if (!fs::is_regular_file(tmp_video, ec) || fs::file_size(tmp_video, ec) == 0)
        fail(where, "", "the video writer produced no file");
      fs::rename(tmp_video, tmp, ec);
      if (ec) fail(where, "", "cannot rename the finished video: " + ec.message());
    } catch (...) {
      std::error_code ignored;
      fs::remove(tmp_video, ignored);
      throw;
    }
  });
}

void write_png(const fs::path& file, const RgbImage& image, int png_compression) {
  const std::string where = file.string();
  if (png_compression < 0 || png_compression > 9) fail(where, "png_compression", "must be in [0, 9]");
  if (image.width < 1 || image.height < 1 ||
      image.rgb.size() != 3 * static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    fail(where, "", "the image is empty or its pixels do not match its size");
  make_folder(file.parent_path(), where);
  cv::Mat bgr;
  std::vector<uchar> bytes;
  const std::vector<int> params{cv::IMWRITE_PNG_COMPRESSION, png_compression};
  if (!cv::imencode(".png", to_bgr(image, bgr), bytes, params)) fail(where, "", "PNG encoding failed");
  write_file_atomic(file, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

void write_frames(const fs::path& out, std::size_t count, const FrameOutputOptions& options,
                  const std::function<void(std::size_t, RgbImage&)>& render_frame) {
  if (options.png_compression < 0 || options.png_compression > 9)
    fail(out.string(), "png_compression", "must be in [0, 9]");
  if (is_video_path(out))
    write_video(out, count, options, render_frame);
  else
    write_png_folder(out, count, options, render_frame);
}

}  // namespace endoproto::render
