#include "formats/vtk/base64.hpp"

#include <algorithm>
#include <array>
#include <cstdint>

namespace endoproto::vtk {

namespace {

constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

constexpr std::array<std::int8_t, 256> make_table() {
  std::array<std::int8_t, 256> t{};
  for (auto& v : t) v = -1;
  for (int i = 0; i < 64; ++i) t[static_cast<unsigned char>(kAlphabet[i])] = static_cast<std::int8_t>(i);
  return t;
}
constexpr auto kTable = make_table();

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

}  // namespace

std::string base64_encode(std::string_view bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 3 <= bytes.size(); i += 3) {
    const std::uint32_t v = (std::uint32_t{static_cast<unsigned char>(bytes[i])} << 16) |
                            (std::uint32_t{static_cast<unsigned char>(bytes[i + 1])} << 8) |
                            std::uint32_t{static_cast<unsigned char>(bytes[i + 2])};
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  const std::size_t rest = bytes.size() - i;
  if (rest > 0) {
    std::uint32_t v = std::uint32_t{static_cast<unsigned char>(bytes[i])} << 16;
    if (rest == 2) v |= std::uint32_t{static_cast<unsigned char>(bytes[i + 1])} << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += rest == 2 ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

bool Base64Decoder::fill(std::size_t count) {
  // Drop consumed bytes now and then so a long stream does not keep all of its past.
  if (consumed_ > (1u << 20) && consumed_ * 2 > buffer_.size()) {
    buffer_.erase(0, consumed_);
    consumed_ = 0;
  }
  if (buffer_.size() - consumed_ < count)
    buffer_.reserve(consumed_ + std::min(count, max_remaining()));
  while (buffer_.size() - consumed_ < count) {
    char quantum[4];
    int n = 0;
    while (n < 4) {
      while (pos_ < text_.size() && is_space(text_[pos_])) ++pos_;
      if (pos_ >= text_.size()) break;
      const char c = text_[pos_];
      if (c != '=' && kTable[static_cast<unsigned char>(c)] < 0) break;
      quantum[n++] = c;
      ++pos_;
    }
    if (n == 0) {
      if (pos_ < text_.size())
        error_ = std::string("invalid base64 character '") + text_[pos_] + "'";
      else
        error_ = "base64 data ends early";
      return false;
    }
    if (n < 4) {
      error_ = pos_ < text_.size() ? std::string("invalid base64 character '") + text_[pos_] + "'"
                                   : "base64 data ends inside a 4-character group";
      return false;
    }
    // "xx==" carries one byte, "xxx=" two; '=' elsewhere is malformed.
    int pad = 0;
    if (quantum[3] == '=') pad = quantum[2] == '=' ? 2 : 1;
    if (quantum[0] == '=' || quantum[1] == '=' || (quantum[2] == '=' && quantum[3] != '=')) {
      error_ = "misplaced base64 padding '='";
      return false;
    }
    std::uint32_t v = 0;
    for (int k = 0; k < 4 - pad; ++k) v |= std::uint32_t(kTable[static_cast<unsigned char>(quantum[k])]) << (18 - 6 * k);
    buffer_ += static_cast<char>((v >> 16) & 0xFF);
    if (pad < 2) buffer_ += static_cast<char>((v >> 8) & 0xFF);
    if (pad < 1) buffer_ += static_cast<char>(v & 0xFF);
  }
  return true;
}

}  // namespace endoproto::vtk
