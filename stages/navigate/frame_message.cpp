#include "stages/navigate/frame_message.hpp"

#include <bit>
#include <cstring>

namespace endoproto::navigate {
namespace {

static_assert(std::endian::native == std::endian::little, "the frame header is written in native order");

template <class T>
void put(std::string& s, std::size_t offset, T v) {
  std::memcpy(s.data() + offset, &v, sizeof v);
}

template <class T>
T get(std::string_view s, std::size_t offset) {
  T v;
  std::memcpy(&v, s.data() + offset, sizeof v);
  return v;
}

}  // namespace

std::string frame_message(const FrameHeader& h, std::string_view jpeg) {
  std::string m(kFrameHeaderBytes + jpeg.size(), '\0');
  std::memcpy(m.data(), "EPF1", 4);
  put(m, 4, h.frame);
  put(m, 8, h.last_seq);
  put(m, 16, h.width);
  put(m, 18, h.height);
  put(m, 24, h.sim_time_s);
  std::memcpy(m.data() + kFrameHeaderBytes, jpeg.data(), jpeg.size());
  return m;
}

std::optional<FrameHeader> read_frame_header(std::string_view m) {
  if (m.size() < kFrameHeaderBytes || m.substr(0, 4) != "EPF1") return std::nullopt;
  FrameHeader h;
  h.frame = get<std::uint32_t>(m, 4);
  h.last_seq = get<std::uint64_t>(m, 8);
  h.width = get<std::uint16_t>(m, 16);
  h.height = get<std::uint16_t>(m, 18);
  h.sim_time_s = get<double>(m, 24);
  return h;
}

}  // namespace endoproto::navigate
