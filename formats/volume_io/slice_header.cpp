#include "formats/volume_io/slice_header.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <string>

#include "formats/error.hpp"
#include "formats/volume_io/file_bytes.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

// Larger sizes than PNG's own limit are refused: OpenCV holds image sizes in int.
constexpr std::int64_t kMaxSide = std::numeric_limits<std::int32_t>::max();

// Greatest ratio of decoded to stored bytes that each compression can reach: deflate 1032:1,
// PackBits 64:1 (2 bytes give a run of 128), LZW 2731:1 (a 12-bit code gives at most 4096
// bytes); others (JPEG, CCITT, LZMA, ZSTD...) get a generous bound.
double expansion_bound(int tiff_compression) {
  switch (tiff_compression) {
    case 1: return 1.0;
    case 32773: return 64.0;
    case 8:
    case 32946: return 1032.0;
    case 5: return 2731.0;
    default: return 65536.0;
  }
}

std::int64_t saturate(double bytes) {
  return bytes >= 9.0e18 ? std::numeric_limits<std::int64_t>::max() : static_cast<std::int64_t>(bytes);
}

// Bytes the pixels take at least once decoded, whatever the interlacing or filtering.
double pixel_bytes(const SlicePageHeader& h) {
  return static_cast<double>(h.height) * std::ceil(static_cast<double>(h.width) * h.samples * h.bits / 8.0);
}

void check_side(const std::string& where, const char* field, std::int64_t v) {
  if (v <= 0 || v > kMaxSide)
    fail(where, field, "is " + std::to_string(v) + " pixels; expected 1 to " + std::to_string(kMaxSide));
}

void check_stored(const std::string& where, const SlicePageHeader& h, double file_bytes, double ratio,
                  const std::string& page) {
  const double need = pixel_bytes(h);
  if (need > ratio * file_bytes + 4096.0)
    fail(where, "size",
         page + std::to_string(h.width) + " x " + std::to_string(h.height) + " pixels of " + std::to_string(h.samples) +
             " x " + std::to_string(h.bits) + " bits claimed by the header cannot be stored in a file of " +
             std::to_string(static_cast<std::int64_t>(file_bytes)) + " bytes (truncated or corrupt)");
}

SlicePageHeader read_png_header(const std::string& where, FileBytes& file, double file_bytes) {
  unsigned char c[21];
  if (!file.read(8, c, sizeof c) || std::memcmp(c + 4, "IHDR", 4) != 0)
    fail(where, "IHDR", "missing: a PNG file starts with its IHDR chunk (truncated or corrupt)");
  const auto u32 = [&](int o) {
    return std::int64_t(c[o]) << 24 | std::int64_t(c[o + 1]) << 16 | std::int64_t(c[o + 2]) << 8 | c[o + 3];
  };
  SlicePageHeader h;
  h.width = u32(8);
  h.height = u32(12);
  check_side(where, "IHDR width", h.width);
  check_side(where, "IHDR height", h.height);
  h.bits = c[16];
  if (h.bits != 1 && h.bits != 2 && h.bits != 4 && h.bits != 8 && h.bits != 16)
    fail(where, "IHDR bit depth", "is " + std::to_string(h.bits) + "; PNG allows 1, 2, 4, 8 or 16");
  switch (c[17]) {
    case 0: case 3: h.samples = 1; break;
    case 2: h.samples = 3; break;
    case 4: h.samples = 2; break;
    case 6: h.samples = 4; break;
    default: fail(where, "IHDR colour type", "is " + std::to_string(c[17]) + "; PNG allows 0, 2, 3, 4 or 6");
  }
  check_stored(where, h, file_bytes, expansion_bound(8), "");
  // The decoder writes into one image of at most 4 channels; it decodes row by row.
  h.decoder_bytes = saturate(static_cast<double>(h.width) * h.height * 4 * (h.bits == 16 ? 2 : 1));
  return h;
}

// Reads a TIFF file's directory chain (classic or BigTIFF, either byte order).
class TiffDirectories {
 public:
  TiffDirectories(const std::string& where, FileBytes& file, const unsigned char* head) : where_(where), file_(file) {
    file_.little = head[0] == 'I';
    big_ = u16(head + 2) == 43;
    if (big_) {
      unsigned char b[16];
      read_at(0, b, 16, "BigTIFF header");
      if (u16(b + 4) != 8 || u16(b + 6) != 0) fail(where_, "BigTIFF header", "offset size is not 8 bytes");
      next_ = u64(b + 8);
    } else {
      unsigned char b[8];
      read_at(0, b, 8, "TIFF header");
      next_ = u32(b + 4);
    }
  }

  bool more() const { return next_ != 0; }

  // The tags of the next directory that size a page: tag -> first value.
  std::map<int, std::uint64_t> next(int page) {
    const std::string field = "directory " + std::to_string(page);
    if (!visited_.insert(next_).second) fail(where_, field, "offset " + std::to_string(next_) + " loops back");
    const std::uint64_t at = next_;
    unsigned char b[20];
    read_at(at, b, big_ ? 8 : 2, field);
    const std::uint64_t entries = big_ ? u64(b) : u16(b);
    const std::size_t entry_bytes = big_ ? 20 : 12, inline_bytes = big_ ? 8 : 4;
    entries_read_ += entries;
    if (entries == 0 || entries > 65535 || entries_read_ > (1u << 22))
      fail(where_, field, "holds " + std::to_string(entries) + " entries (corrupt)");
    std::map<int, std::uint64_t> tags;
    const std::uint64_t first = at + (big_ ? 8 : 2);
    for (std::uint64_t e = 0; e < entries; ++e) {
      read_at(first + e * entry_bytes, b, entry_bytes, field);
      const int tag = static_cast<int>(u16(b)), type = static_cast<int>(u16(b + 2));
      if (!sizes_page(tag)) continue;
      const std::uint64_t count = big_ ? u64(b + 4) : u32(b + 4);
      const unsigned char* value = b + (big_ ? 12 : 8);
      const std::size_t size = type == 3 ? 2 : type == 4 ? 4 : type == 16 ? 8 : 0;
      const std::string tag_field = field + " tag " + std::to_string(tag);
      if (size == 0) fail(where_, tag_field, "has type " + std::to_string(type) + "; expected SHORT, LONG or LONG8");
      if (count == 0) fail(where_, tag_field, "holds no value");
      unsigned char out[8];
      if (count * size > inline_bytes) {  // the values are stored elsewhere: the first is enough
        read_at(big_ ? u64(value) : u32(value), out, size, tag_field);
        value = out;
      }
      const std::uint64_t v = size == 2 ? u16(value) : size == 4 ? u32(value) : u64(value);
      const auto [it, inserted] = tags.emplace(tag, v);
      if (!inserted && it->second != v)
        fail(where_, tag_field, "appears twice, as " + std::to_string(it->second) + " and " + std::to_string(v));
    }
    read_at(first + entries * entry_bytes, b, big_ ? 8 : 4, field + " next offset");
    next_ = big_ ? u64(b) : u32(b);
    return tags;
  }

 private:
  static bool sizes_page(int tag) {
    return tag == 256 || tag == 257 || tag == 258 || tag == 259 || tag == 277 || tag == 278 || tag == 322 ||
           tag == 323;
  }

  void read_at(std::uint64_t offset, unsigned char* dst, std::size_t n, const std::string& field) {
    if (!file_.read(offset, dst, n)) fail(where_, field, "lies past the end of the file (truncated or corrupt)");
  }
  std::uint64_t u16(const unsigned char* p) const { return file_.u16(p); }
  std::uint64_t u32(const unsigned char* p) const { return file_.u32(p); }
  std::uint64_t u64(const unsigned char* p) const { return file_.u64(p); }

  const std::string& where_;
  FileBytes& file_;
  bool big_ = false;
  std::uint64_t next_ = 0, entries_read_ = 0;
  std::set<std::uint64_t> visited_;
};

SlicePageHeader tiff_page(const std::string& where, const std::map<int, std::uint64_t>& tags, double file_bytes,
                          int page, bool multipage) {
  const std::string prefix = multipage ? "page " + std::to_string(page) + ": " : std::string();
  const auto get = [&](int tag, std::uint64_t fallback) {
    const auto it = tags.find(tag);
    return it == tags.end() ? fallback : it->second;
  };
  const auto side = [&](int tag, const char* name) {
    if (!tags.count(tag)) fail(where, prefix + name, "missing (tag " + std::to_string(tag) + ")");
    const std::uint64_t v = tags.at(tag);
    const std::int64_t s = v > std::uint64_t(kMaxSide) ? kMaxSide + 1 : static_cast<std::int64_t>(v);
    check_side(where, (prefix + name).c_str(), s);
    return s;
  };
  SlicePageHeader h;
  h.width = side(256, "ImageWidth");
  h.height = side(257, "ImageLength");
  const std::uint64_t bits = get(258, 1), samples = get(277, 1);
  if (bits == 0 || bits > 64)
    fail(where, prefix + "BitsPerSample", "is " + std::to_string(bits) + "; expected 1 to 64");
  if (samples == 0 || samples > 4)
    fail(where, prefix + "SamplesPerPixel",
         "is " + std::to_string(samples) + "; slices are grey (1 sample, or up to 4 for equal colour channels)");
  h.bits = static_cast<int>(bits);
  h.samples = static_cast<int>(samples);
  check_stored(where, h, file_bytes, expansion_bound(static_cast<int>(std::min<std::uint64_t>(get(259, 1), 65535))),
               prefix);

  // OpenCV decodes a strip (RowsPerStrip rows, the whole image when absent) or a tile at a time
  // into a buffer of 4 channels at 8 bits, of the page's own channels above, sized from the
  // header, not clipped to the image: a header can make that buffer huge for a small image.
  const bool tiled = tags.count(322) || tags.count(323);
  const double tile_w = tiled ? static_cast<double>(get(322, 0)) : static_cast<double>(h.width);
  double tile_h = tiled ? static_cast<double>(get(323, 0)) : static_cast<double>(get(278, 0xffffffffu));
  if (!tiled && (tile_h == 0 || tile_h == 0xffffffffu)) tile_h = static_cast<double>(h.height);
  const double image_pixels = static_cast<double>(h.width) * static_cast<double>(h.height);
  if (tile_w * tile_h > std::max(image_pixels, 4194304.0) || tile_w == 0 || tile_h == 0)
    fail(where, prefix + (tiled ? "TileWidth/TileLength" : "RowsPerStrip"),
         "gives a " + std::string(tiled ? "tile" : "strip") + " of " + std::to_string(std::int64_t(tile_w)) + " x " +
             std::to_string(std::int64_t(tile_h)) + " pixels for a " + std::to_string(h.width) + " x " +
             std::to_string(h.height) + " image (corrupt)");
  const double sample_bytes = std::max(1.0, std::ceil(h.bits / 8.0));
  const double buffer = tile_w * tile_h * (h.bits <= 8 ? 4.0 : h.samples) * sample_bytes;
  h.decoder_bytes = saturate(image_pixels * 4.0 * sample_bytes + buffer);
  return h;
}

}  // namespace

std::vector<SlicePageHeader> read_slice_headers(const fs::path& path, std::int64_t max_pages) {
  const std::string where = path.string();
  FileBytes file(path);
  if (!file.ok()) fail(where, "", "cannot open for reading");
  const double file_bytes = static_cast<double>(file.size());
  unsigned char head[8] = {0};
  const std::uint64_t got = std::min<std::uint64_t>(8, file.size());
  if (!file.read(0, head, got)) fail(where, "", "cannot be read");
  static const unsigned char png_signature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (got == 8 && std::memcmp(head, png_signature, 8) == 0) return {read_png_header(where, file, file_bytes)};

  const bool tiff = got >= 4 && ((head[0] == 'I' && head[1] == 'I' && (head[2] == 42 || head[2] == 43) && head[3] == 0) ||
                                        (head[0] == 'M' && head[1] == 'M' && head[2] == 0 && (head[3] == 42 || head[3] == 43)));
  if (!tiff) fail(where, "image", "is not a PNG or TIFF file (unreadable, empty or other content)");
  TiffDirectories dirs(where, file, head);
  if (!dirs.more()) fail(where, "TIFF header", "names no image directory");
  std::vector<std::map<int, std::uint64_t>> tags;
  while (dirs.more() && static_cast<std::int64_t>(tags.size()) < max_pages)
    tags.push_back(dirs.next(static_cast<int>(tags.size())));
  std::vector<SlicePageHeader> pages;
  pages.reserve(tags.size());
  for (std::size_t p = 0; p < tags.size(); ++p)
    pages.push_back(tiff_page(where, tags[p], file_bytes, static_cast<int>(p), tags.size() > 1));
  return pages;
}

}  // namespace endoproto
