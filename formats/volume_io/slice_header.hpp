// Page headers of PNG and TIFF slice files, read without decoding a pixel, so that what a decoder
// would allocate for a page is known (and refused where a header lies) before it allocates.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace endoproto {

struct SlicePageHeader {
  std::int64_t width = 0, height = 0;  // pixels
  int samples = 1;                     // per pixel
  int bits = 8;                        // per sample
  // Bytes the decoder (OpenCV's PNG or TIFF reader) allocates for this page: its output image plus
  // its strip or tile buffer. An upper bound.
  std::int64_t decoder_bytes = 0;
};

// The headers of the first `max_pages` pages of a PNG (one page) or TIFF (classic or BigTIFF,
// following the directory chain) file. Throws FormatError naming the file where a header is
// missing, not understood or inconsistent, or where it claims more pixel data than the file
// could hold under its compression (a header that lies about its size is never decoded): such
// a file is truncated or corrupt.
std::vector<SlicePageHeader> read_slice_headers(const std::filesystem::path& path, std::int64_t max_pages);

}  // namespace endoproto
