#include "formats/png_encode.hpp"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "formats/zlib_codec.hpp"

namespace endoproto {

namespace {

void put_u32_be(std::string& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out += static_cast<char>((v >> s) & 0xff);
}

void put_chunk(std::string& out, const char type[4], const std::string& data) {
  put_u32_be(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t start = out.size();
  out.append(type, 4);
  out += data;
  const auto* p = reinterpret_cast<const Bytef*>(out.data() + start);
  put_u32_be(out, static_cast<std::uint32_t>(crc32(0L, p, static_cast<uInt>(out.size() - start))));
}

int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : (pb <= pc ? b : c);
}

}  // namespace

std::string encode_png(const std::uint8_t* pixels, int width, int height, int channels, std::size_t stride,
                       bool fast) {
  if (width <= 0 || height <= 0 || width > (1 << 24) || height > (1 << 24))
    throw std::invalid_argument("encode_png: image size out of range");
  if (channels != 1 && channels != 3 && channels != 4)
    throw std::invalid_argument("encode_png: 1, 3 or 4 channels");
  const std::size_t row = static_cast<std::size_t>(width) * static_cast<std::size_t>(channels);
  const int bpp = channels;  // bytes per pixel, the filters' left neighbour distance

  // Rows are filtered one at a time and fed to zlib as they come: no copy of the image is held.
  ZlibDeflater zlib(fast ? 1 : 6, /*rle=*/fast);
  zlib.reserve(fast ? row * static_cast<std::size_t>(height) / 8 + 64 : row * static_cast<std::size_t>(height) / 4 + 64);
  std::vector<std::uint8_t> line(row + 1);
  std::array<std::vector<std::uint8_t>, 5> candidate;
  for (auto& c : candidate) c.resize(row);
  const std::vector<std::uint8_t> zero_row(row, 0);
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* cur = pixels + static_cast<std::size_t>(y) * stride;
    const std::uint8_t* up = y > 0 ? pixels + static_cast<std::size_t>(y - 1) * stride : zero_row.data();
    const bool last = y + 1 == height;
    if (fast) {  // "up" for every row: one pass, and a flat background filters to zeros
      line[0] = 2;
      for (std::size_t i = 0; i < row; ++i) line[i + 1] = static_cast<std::uint8_t>(cur[i] - up[i]);
      zlib.add(std::string_view(reinterpret_cast<const char*>(line.data()), line.size()), last);
      continue;
    }
    // Each filter in its own loop (no branch per byte): the first bpp bytes have no left
    // neighbour (a = c = 0), the rest do.
    const std::size_t n = row, l = std::min<std::size_t>(static_cast<std::size_t>(bpp), row);
    std::uint8_t* f0 = candidate[0].data();
    std::uint8_t* f1 = candidate[1].data();
    std::uint8_t* f2 = candidate[2].data();
    std::uint8_t* f3 = candidate[3].data();
    std::uint8_t* f4 = candidate[4].data();
    for (std::size_t i = 0; i < l; ++i) {
      f0[i] = cur[i];
      f1[i] = cur[i];
      f2[i] = static_cast<std::uint8_t>(cur[i] - up[i]);
      f3[i] = static_cast<std::uint8_t>(cur[i] - up[i] / 2);
      f4[i] = static_cast<std::uint8_t>(cur[i] - up[i]);  // Paeth of (0, b, 0) is b
    }
    for (std::size_t i = l; i < n; ++i) {
      const int a = cur[i - bpp], b = up[i], c = up[i - bpp];
      f0[i] = cur[i];
      f1[i] = static_cast<std::uint8_t>(cur[i] - a);
      f2[i] = static_cast<std::uint8_t>(cur[i] - b);
      f3[i] = static_cast<std::uint8_t>(cur[i] - (a + b) / 2);
      f4[i] = static_cast<std::uint8_t>(cur[i] - paeth(a, b, c));
    }
    long best_sum = -1;
    int best = 0;
    for (int f = 0; f < 5; ++f) {
      long sum = 0;
      for (const std::uint8_t v : candidate[static_cast<std::size_t>(f)]) sum += v < 128 ? v : 256 - v;  // as signed
      if (best_sum < 0 || sum < best_sum) {
        best_sum = sum;
        best = f;
      }
    }
    line[0] = static_cast<std::uint8_t>(best);
    std::copy(candidate[static_cast<std::size_t>(best)].begin(), candidate[static_cast<std::size_t>(best)].end(),
              line.begin() + 1);
    zlib.add(std::string_view(reinterpret_cast<const char*>(line.data()), line.size()), last);
  }

  std::string ihdr;
  put_u32_be(ihdr, static_cast<std::uint32_t>(width));
  put_u32_be(ihdr, static_cast<std::uint32_t>(height));
  ihdr += static_cast<char>(8);                                            // bit depth
  ihdr += static_cast<char>(channels == 1 ? 0 : (channels == 3 ? 2 : 6));  // colour type
  ihdr += std::string(3, '\0');  // deflate compression, adaptive filtering, no interlace

  const std::string idat = zlib.take();
  std::string out("\x89PNG\r\n\x1a\n", 8);
  out.reserve(idat.size() + 64);
  put_chunk(out, "IHDR", ihdr);
  put_chunk(out, "IDAT", idat);
  put_chunk(out, "IEND", std::string());
  return out;
}

}  // namespace endoproto
