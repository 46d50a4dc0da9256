// zlib and gzip streams, with the decompressed size bounded before memory is committed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

namespace endoproto {

// Inflates a zlib or gzip stream (detected from its header). `expected_size` >= 0 demands exactly
// that many output bytes; otherwise output is accepted up to `max_bytes`. Throws FormatError with
// `where`/`field` on a corrupt, truncated or oversized stream.
std::string inflate_bytes(std::string_view compressed, std::int64_t expected_size,
                          std::int64_t max_bytes, std::string_view where, std::string_view field);

// zlib stream (RFC 1950), as MetaImage and VTK XML use.
std::string deflate_zlib(std::string_view raw, int level = 6);

// gzip stream (RFC 1952), as .nii.gz and NRRD "encoding: gzip" use.
std::string deflate_gzip(std::string_view raw, int level = 6);

// A zlib (or gzip) stream built from pieces, for data that is produced a little at a time (PNG
// rows): no copy of the whole input is ever held. `rle` keeps run-length matches only (Z_RLE),
// several times faster on filtered image rows, which are mostly runs.
class ZlibDeflater {
 public:
  ZlibDeflater(int level, bool rle, bool gzip = false);
  ~ZlibDeflater();
  ZlibDeflater(const ZlibDeflater&) = delete;
  ZlibDeflater& operator=(const ZlibDeflater&) = delete;
  void reserve(std::size_t bytes) { out_.reserve(bytes); }
  void add(std::string_view raw, bool last);  // `last`: the final piece, which ends the stream
  std::string take();                         // the stream, once the last piece was added

 private:
  struct Stream;
  std::unique_ptr<Stream> stream_;
  std::string out_;
  bool finished_ = false;
};

}  // namespace endoproto
