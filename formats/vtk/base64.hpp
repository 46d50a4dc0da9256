// Base64 (RFC 4648) as VTK XML uses it for binary data arrays.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace endoproto::vtk {

std::string base64_encode(std::string_view bytes);

// Decodes base64 text incrementally. Whitespace is skipped anywhere, and a padded quantum may be
// followed by more quanta: VTK encodes an array's header and its data as separate base64 runs
// when compressing (the header is rewritten after the blocks), and as one run otherwise, so
// decoding the concatenation quantum by quantum yields header and data in both cases.
class Base64Decoder {
 public:
  explicit Base64Decoder(std::string_view text) : text_(text) {}

  // Decodes until at least `count` bytes are buffered or the text ends (or stops at a character
  // that is neither base64 nor whitespace). Returns false if fewer than `count` bytes could be
  // decoded; error() then says why.
  bool fill(std::size_t count);
  // Buffered bytes not yet consumed.
  std::string_view available() const { return std::string_view(buffer_).substr(consumed_); }
  void consume(std::size_t n) { consumed_ += n; }
  // Upper bound of the bytes still obtainable (buffered plus what the remaining text can hold).
  std::size_t max_remaining() const { return buffer_.size() - consumed_ + (text_.size() - pos_) / 4 * 3; }
  // Position in the text of the next undecoded character.
  std::size_t position() const { return pos_; }
  const std::string& error() const { return error_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::string buffer_;
  std::size_t consumed_ = 0;
  std::string error_;
};

}  // namespace endoproto::vtk
