// zlib and gzip streams, with the decompressed size bounded before memory is committed.
#pragma once

#include <cstdint>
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

}  // namespace endoproto
