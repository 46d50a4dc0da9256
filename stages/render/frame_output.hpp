// Where endoproto-render puts its frames: PNG files frame_00000.png, frame_00001.png, ... in a
// folder, or one MPEG-4 video (OpenCV's VideoWriter, fourcc mp4v). Every file appears whole or
// not at all: PNGs go through write_file_atomic, the video is written under a temporary name
// and renamed once complete.
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>

#include "stages/render/renderer.hpp"

namespace endoproto::render {

// A path ending in .mp4 (any case) is a video; anything else a folder of PNG frames.
bool is_video_path(const std::filesystem::path& out);

// The name of frame `index` inside a frame folder.
std::string frame_file_name(std::size_t index);

struct FrameOutputOptions {
  double fps = 25.0;          // video frame rate
  int png_compression = 1;    // zlib level 0..9: 1 is several times faster than 9, files ~20% larger
};

// Renders `count` frames through `render_frame(i, image)` (which fills `image`) and writes them
// to `out`. Creates the folder (or the video's parent folder) when needed. In a folder, frames
// frame_NNNNN.png left by an earlier, longer run beyond the new last index are removed, so the
// folder holds exactly this run's frames. Throws FormatError naming `out` when the folder cannot
// be created, a file cannot be written, or the video writer cannot be opened.
// Writes one image as a PNG file, atomically (creating its folder when needed). Throws
// FormatError naming `file` when it cannot be encoded or written.
void write_png(const std::filesystem::path& file, const RgbImage& image, int png_compression = 6);

void write_frames(const std::filesystem::path& out, std::size_t count, const FrameOutputOptions& options,
                  const std::function<void(std::size_t, RgbImage&)>& render_frame);

}  // namespace endoproto::render
