#include "formats/frame.hpp"

#include <algorithm>
#include <cctype>

namespace endoproto {

std::optional<Frame> parse_frame(std::string_view text) {
  std::string s(text);
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  if (s == "lps") return Frame::LPS;
  if (s == "ras") return Frame::RAS;
  return std::nullopt;
}

}  // namespace endoproto
