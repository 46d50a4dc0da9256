// The binary WebSocket message that carries one head-camera frame to the page: a fixed 32-byte
// little-endian header, then the JPEG bytes. The header lets the page and the benchmark match a
// command (its seq) to the first frame that shows its effect.
//
//   offset  size  field
//   0       4     magic "EPF1"
//   4       4     frame number (uint32, from 0, one per rendered frame)
//   8       8     last_seq: the seq of the last command applied to the state the frame shows (uint64)
//   16      2     width, pixels (uint16)
//   18      2     height, pixels (uint16)
//   20      4     zero
//   24      8     simulated time of that state, s (float64)
//   32      ...   JPEG
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace endoproto::navigate {

inline constexpr std::size_t kFrameHeaderBytes = 32;

struct FrameHeader {
  std::uint32_t frame = 0;
  std::uint64_t last_seq = 0;
  std::uint16_t width = 0;
  std::uint16_t height = 0;
  double sim_time_s = 0.0;
};

std::string frame_message(const FrameHeader& header, std::string_view jpeg);

// The header of a frame message; nullopt when it is shorter than the header or its magic differs.
std::optional<FrameHeader> read_frame_header(std::string_view message);

}  // namespace endoproto::navigate
