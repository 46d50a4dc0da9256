// PNG encoding of 8-bit images (PNG 1.2 / ISO 15948: IHDR, one zlib IDAT, IEND), for the
// programs that only write pictures (simulation snapshots): OpenCV's codec library would load
// over a hundred shared libraries at start-up (through GDAL) to do the same.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace endoproto {

// `channels` = 1 (grey), 3 (RGB) or 4 (RGBA), 8 bits each; rows top to bottom, `stride` bytes
// apart. Each row takes the filter (none, sub, up, average, Paeth) with the smallest sum of
// absolute filtered bytes, the heuristic the PNG specification recommends. `fast` filters every
// row by "up" and compresses with run-length matches only (several times faster, somewhat
// larger: for runs that write many frames).
// Throws std::invalid_argument on a size or channel count PNG cannot hold.
std::string encode_png(const std::uint8_t* pixels, int width, int height, int channels, std::size_t stride,
                       bool fast = false);

}  // namespace endoproto
