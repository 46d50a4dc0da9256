#include "formats/volume_io/dicom_layout.hpp"

#include <algorithm>
#include <cstring>
#include <limits>

#include "formats/volume_io/file_bytes.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxDepth = 32;  // sequences nest a few levels in real files
constexpr std::uint64_t kUndefined = 0xffffffffu;

std::string hex4(std::uint32_t v) {
  static const char* digits = "0123456789abcdef";
  std::string s(4, '0');
  for (int i = 3; i >= 0; --i, v >>= 4) s[static_cast<std::size_t>(i)] = digits[v & 0xf];
  return s;
}

struct Fault {
  DicomLayoutFault fault;
};

struct ElementHeader {
  std::uint32_t group = 0, element = 0;
  char vr[2] = {0, 0};
  bool has_vr = false;
  std::uint64_t size = 0;    // bytes of the header
  std::uint64_t length = 0;  // declared value length, kUndefined for undefined
};

bool valid_vr(const char* vr) {
  static const char* all[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FL", "FD", "IS", "LO",
                              "LT", "OB", "OD", "OF", "OL", "OV", "OW", "PN", "SH", "SL", "SQ",
                              "SS", "ST", "SV", "TM", "UC", "UI", "UL", "UN", "UR", "US", "UT", "UV"};
  for (const char* v : all)
    if (vr[0] == v[0] && vr[1] == v[1]) return true;
  return false;
}

bool long_form_vr(const char* vr) {
  static const char* all[] = {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "SV", "UC", "UN", "UR", "UT", "UV"};
  for (const char* v : all)
    if (vr[0] == v[0] && vr[1] == v[1]) return true;
  return false;
}

bool starts_with_dicm(FileBytes& file) {
  unsigned char b[4];
  return file.read(128, b, 4) && std::memcmp(b, "DICM", 4) == 0;
}

bool is_vr(const ElementHeader& h, const char* vr) { return h.has_vr && h.vr[0] == vr[0] && h.vr[1] == vr[1]; }

class LayoutWalker {
 public:
  explicit LayoutWalker(const fs::path& path) : file_(path), size_(file_.size()) {}

  std::optional<DicomLayoutFault> run() {
    try {
      walk();
    } catch (const Fault& f) {
      return f.fault;
    }
    return std::nullopt;
  }

 private:
  void walk() {
    if (!file_.ok()) return;  // unreadable: the reader reports it
    std::uint64_t pos = 0;
    if (starts_with_dicm(file_)) pos = 132;

    // File meta group: explicit VR little endian whatever the data set's encoding.
    std::string syntax;
    file_.little = true;
    ElementHeader h;
    while (pos < size_ && peek_group(pos) == 0x0002) {
      h = header(pos, true);
      if (h.length == kUndefined) fault(h, pos, "has an undefined length in the file meta group");
      check_fits(h, pos, size_, "the end of the file");
      if (h.element == 0x0010 && h.length <= 64) {
        char value[64];
        read_or_fault(pos + h.size, reinterpret_cast<unsigned char*>(value), h.length, h, pos);
        syntax.assign(value, h.length);
        while (!syntax.empty() && (syntax.back() == '\0' || syntax.back() == ' ')) syntax.pop_back();
      }
      pos += h.size + h.length;
    }
    if (syntax == "1.2.840.10008.1.2.1.99") return;  // deflated: the layout is not in the file's bytes
    file_.little = syntax != "1.2.840.10008.1.2.2";
    bool explicit_vr = syntax != "1.2.840.10008.1.2";
    // GDCM, like most readers, follows the data set where the meta group is wrong about it (or
    // missing): an "explicit" data set whose first element has no VR is read as implicit, and the
    // converse.
    if (pos + 6 <= size_) {
      unsigned char first[6];
      read_bytes(pos, first, 6);
      const char vr[2] = {static_cast<char>(first[4]), static_cast<char>(first[5])};
      explicit_vr = valid_vr(vr);
    }
    elements(pos, std::nullopt, 0, explicit_vr, true);
  }

  // The data elements from `pos` to `end`, or when `end` is not given to the item delimiter (an
  // item of undefined length) or, at the top level, to the end of the file. Returns the offset
  // after them.
  std::uint64_t elements(std::uint64_t pos, std::optional<std::uint64_t> end, int depth, bool explicit_vr,
                         bool top) {
    if (depth > kMaxDepth) throw Fault{{"DataSet", "sequences nest deeper than " + std::to_string(kMaxDepth) +
                                                       " levels at byte " + std::to_string(pos) + " (corrupt)"}};
    const std::uint64_t limit = end ? *end : size_;
    const char* limit_name = end ? "the end of its item" : "the end of the file";
    for (;;) {
      if (pos == limit && (end || top)) return pos;
      if (top && all_zero_from(pos)) return size_;  // zero padding after the data set
      if (pos + 8 > limit)
        throw Fault{{"DataSet", std::string("an element header at byte ") + std::to_string(pos) +
                                    " is cut by " + (pos + 8 > size_ ? std::string("the end of the file (truncated?)")
                                                                     : std::string(limit_name))}};
      const ElementHeader h = header(pos, explicit_vr);
      if (h.group == 0xfffe) {
        if (h.element == 0xe00d && !end && !top) return pos + 8;  // the item's delimiter
        fault(h, pos, "is an item tag where a data element was expected");
      }
      if (h.has_vr && !valid_vr(h.vr))
        fault(h, pos, std::string("has no valid value representation ('") + printable(h.vr[0]) + printable(h.vr[1]) +
                          "')");
      if (h.length == kUndefined) {
        // Pixel data may be encapsulated at any depth (an icon's, in IconImageSequence).
        const bool pixels = h.group == 0x7fe0 && h.element == 0x0010;
        if (h.has_vr && !pixels && !is_vr(h, "SQ") && !is_vr(h, "UN"))
          fault(h, pos, std::string("has an undefined length, allowed only on sequences (its VR is ") + h.vr[0] +
                            h.vr[1] + ")");
        // Encapsulated pixels are fragments of bytes; the items of a sequence are data sets (in
        // implicit VR inside UN).
        pos = items(pos + h.size, std::nullopt, depth + 1, !pixels, explicit_vr && !is_vr(h, "UN"), h, pos);
        continue;
      }
      check_fits(h, pos, limit, limit_name);
      const std::uint64_t value = pos + h.size;
      if (is_vr(h, "SQ") || ((!h.has_vr || is_vr(h, "UN")) && h.length >= 8 && starts_with_item(value)))
        items(value, value + h.length, depth + 1, true, explicit_vr && !is_vr(h, "UN"), h, pos);
      pos = value + h.length;
    }
  }

  // The items of a sequence (or the fragments of encapsulated pixel data) from `pos` to `end`,
  // or when `end` is not given to the sequence delimiter. Returns the offset after them.
  std::uint64_t items(std::uint64_t pos, std::optional<std::uint64_t> end, int depth, bool datasets,
                      bool explicit_vr, const ElementHeader& owner, std::uint64_t owner_pos) {
    if (depth > kMaxDepth) fault(owner, owner_pos, "nests sequences deeper than " + std::to_string(kMaxDepth) + " levels");
    const std::uint64_t limit = end ? *end : size_;
    for (;;) {
      if (end && pos == *end) return pos;
      if (pos + 8 > limit)
        fault(owner, owner_pos,
              end ? "has items that overrun its length"
                  : "has no sequence delimiter before the end of the file (truncated?)");
      const ElementHeader h = header(pos, false);
      if (h.group == 0xfffe && h.element == 0xe0dd) {
        if (!end) return pos + 8;
        pos += 8;
        continue;
      }
      if (h.group != 0xfffe || h.element != 0xe000)
        fault(owner, owner_pos, "holds (" + hex4(h.group) + "," + hex4(h.element) + ") at byte " +
                                    std::to_string(pos) + " where an item was expected");
      if (h.length == kUndefined) {
        if (!datasets) fault(owner, owner_pos, "has a pixel data fragment of undefined length");
        pos = elements(pos + 8, std::nullopt, depth, explicit_vr, false);
        continue;
      }
      if (pos + 8 + h.length > limit)
        fault(owner, owner_pos, "has an item at byte " + std::to_string(pos) + " that declares " +
                                    std::to_string(h.length) + " bytes, past " +
                                    (end ? std::string("the sequence's length") : std::string("the end of the file")) +
                                    " (truncated or corrupt)");
      if (datasets) elements(pos + 8, pos + 8 + h.length, depth, explicit_vr, false);
      pos += 8 + h.length;
    }
  }

  ElementHeader header(std::uint64_t pos, bool explicit_vr) {
    unsigned char b[12];
    ElementHeader h;
    if (!read_bytes(pos, b, 8))
      throw Fault{{"DataSet", "an element header at byte " + std::to_string(pos) + " is cut by the end of the file"}};
    h.group = u16(b);
    h.element = u16(b + 2);
    if (h.group == 0xfffe || !explicit_vr) {  // items, delimiters and implicit VR: tag, 4-byte length
      h.size = 8;
      h.length = u32(b + 4);
      return h;
    }
    h.has_vr = true;
    h.vr[0] = static_cast<char>(b[4]);
    h.vr[1] = static_cast<char>(b[5]);
    if (long_form_vr(h.vr)) {
      if (!read_bytes(pos, b, 12)) fault(h, pos, "has a header cut by the end of the file");
      h.size = 12;
      h.length = u32(b + 8);
    } else {
      h.size = 8;
      h.length = u16(b + 6);
    }
    return h;
  }

  void check_fits(const ElementHeader& h, std::uint64_t pos, std::uint64_t limit, const char* limit_name) {
    const std::uint64_t end = pos + h.size + h.length;
    if (end <= limit) return;
    const bool pixels = h.group == 0x7fe0 && h.element == 0x0010;
    if (pixels && limit == size_)
      throw Fault{{"PixelData", "ends " + std::to_string(end - size_) +
                                    " bytes beyond the end of the file (truncated file?)"}};
    fault(h, pos, "declares " + std::to_string(h.length) + " bytes, past " + limit_name + " at byte " +
                      std::to_string(limit) + " (truncated or corrupt)");
  }

  [[noreturn]] void fault(const ElementHeader& h, std::uint64_t pos, const std::string& what) {
    throw Fault{{"element (" + hex4(h.group) + "," + hex4(h.element) + ")",
                 "at byte " + std::to_string(pos) + " " + what}};
  }

  void read_or_fault(std::uint64_t pos, unsigned char* out, std::uint64_t n, const ElementHeader& h,
                     std::uint64_t at) {
    if (!read_bytes(pos, out, n)) fault(h, at, "cannot be read");
  }

  bool read_bytes(std::uint64_t pos, unsigned char* out, std::uint64_t n) {
    if (pos > size_ || n > size_ - pos) return false;
    return file_.read(pos, out, n);
  }

  std::uint32_t peek_group(std::uint64_t pos) {
    unsigned char b[2];
    return read_bytes(pos, b, 2) ? std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 : 0xffffffffu;
  }

  bool starts_with_item(std::uint64_t pos) {
    unsigned char b[4];
    return read_bytes(pos, b, 4) && u16(b) == 0xfffe && u16(b + 2) == 0xe000;
  }

  // Called before every top-level element: one byte decides for all but zero padding.
  bool all_zero_from(std::uint64_t pos) {
    if (pos >= size_ || size_ - pos > (1u << 20)) return false;
    unsigned char b[4096];
    if (!read_bytes(pos, b, 1) || b[0] != 0) return false;
    for (std::uint64_t at = pos; at < size_;) {
      const std::uint64_t n = std::min<std::uint64_t>(sizeof b, size_ - at);
      if (!read_bytes(at, b, n)) return false;
      for (std::uint64_t i = 0; i < n; ++i)
        if (b[i] != 0) return false;
      at += n;
    }
    return true;
  }

  static char printable(char c) { return c >= 32 && c < 127 ? c : '?'; }

  std::uint32_t u16(const unsigned char* p) const { return static_cast<std::uint32_t>(file_.u16(p)); }
  std::uint32_t u32(const unsigned char* p) const { return static_cast<std::uint32_t>(file_.u32(p)); }

  FileBytes file_;
  std::uint64_t size_;
};

}  // namespace

std::optional<DicomLayoutFault> dicom_layout_fault(const fs::path& path) { return LayoutWalker(path).run(); }

bool has_dicm_magic(const fs::path& path) {
  FileBytes file(path);
  return starts_with_dicm(file);
}

}  // namespace endoproto
