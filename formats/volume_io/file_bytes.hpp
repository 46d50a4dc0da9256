// Random access to the bytes of a file whose layout a reader checks before a decoder sees it
// (TIFF directory chains, DICOM elements): bounded reads at an offset, and unsigned integers in
// the file's byte order. Reads never go past the file's end as measured when it was opened.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>

namespace endoproto {

class FileBytes {
 public:
  explicit FileBytes(const std::filesystem::path& path) : in_(path, std::ios::binary) {
    std::error_code ec;
    const auto n = std::filesystem::file_size(path, ec);
    ok_ = static_cast<bool>(in_) && !ec;
    size_ = ok_ ? static_cast<std::uint64_t>(n) : 0;
  }

  bool ok() const { return ok_; }  // opened, and its size known
  std::uint64_t size() const { return size_; }

  // The n bytes at `offset` into dst; false (dst unspecified) when they do not all lie in the file.
  bool read(std::uint64_t offset, unsigned char* dst, std::uint64_t n) {
    if (!ok_ || offset > size_ || n > size_ - offset) return false;
    in_.clear();
    in_.seekg(static_cast<std::streamoff>(offset));
    return static_cast<bool>(in_.read(reinterpret_cast<char*>(dst), static_cast<std::streamsize>(n)));
  }

  // Byte order of the integers below: little-endian unless the file says otherwise.
  bool little = true;
  std::uint64_t u16(const unsigned char* p) const {
    return little ? std::uint64_t(p[0]) | std::uint64_t(p[1]) << 8 : std::uint64_t(p[1]) | std::uint64_t(p[0]) << 8;
  }
  std::uint64_t u32(const unsigned char* p) const {
    return little ? u16(p) | u16(p + 2) << 16 : u16(p + 2) | u16(p) << 16;
  }
  std::uint64_t u64(const unsigned char* p) const {
    return little ? u32(p) | u32(p + 4) << 32 : u32(p + 4) | u32(p) << 32;
  }

 private:
  std::ifstream in_;
  std::uint64_t size_ = 0;
  bool ok_ = false;
};

}  // namespace endoproto
