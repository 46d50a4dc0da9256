#include "formats/zlib_codec.hpp"

#include <zlib.h>

#include <algorithm>
#include <limits>
#include <memory>
#include <stdexcept>

#include "formats/error.hpp"

namespace endoproto {

std::string inflate_bytes(std::string_view compressed, std::int64_t expected_size,
                          std::int64_t max_bytes, std::string_view where, std::string_view field) {
  if (expected_size > max_bytes)
    fail(where, field, "declared size " + std::to_string(expected_size) + " exceeds the limit");
  // Deflate cannot expand data by more than about 1032:1, so a larger declared size is a lie
  // that must not be allowed to commit memory.
  if (expected_size > static_cast<std::int64_t>(compressed.size()) * 1032 + 1024)
    fail(where, field, "declared size " + std::to_string(expected_size) + " bytes cannot come from " +
                           std::to_string(compressed.size()) + " compressed bytes");
  z_stream zs{};
  // 32 + MAX_WBITS: automatic zlib/gzip header detection.
  if (inflateInit2(&zs, 32 + MAX_WBITS) != Z_OK) fail(where, field, "cannot initialise zlib");
  std::string out;
  const std::int64_t cap = expected_size >= 0 ? expected_size : max_bytes;
  out.resize(static_cast<size_t>(
      expected_size >= 0 ? expected_size
                         : std::min<std::int64_t>(cap, std::max<size_t>(compressed.size() * 4, 1024))));
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data()));
  size_t in_left = compressed.size();
  size_t produced = 0;
  int rc = Z_OK;
  while (true) {
    if (produced == out.size()) {
      if (static_cast<std::int64_t>(out.size()) >= cap) {
        // Full: the stream must end here. Probe for more output with a one-byte buffer.
        char probe;
        zs.next_out = reinterpret_cast<Bytef*>(&probe);
        zs.avail_out = 1;
        const uInt chunk = static_cast<uInt>(std::min<size_t>(in_left, std::numeric_limits<uInt>::max()));
        zs.avail_in = chunk;
        rc = inflate(&zs, Z_NO_FLUSH);
        in_left -= chunk - zs.avail_in;
        if (rc == Z_STREAM_END && zs.avail_out == 1) break;
        inflateEnd(&zs);
        if (zs.avail_out == 0)
          fail(where, field, expected_size >= 0 ? "decompressed data longer than declared"
                                                : "decompressed data exceeds the size limit");
        if (rc == Z_STREAM_END) break;
        fail(where, field, "truncated or corrupt compressed stream");
      }
      out.resize(static_cast<size_t>(std::min<std::int64_t>(cap, static_cast<std::int64_t>(out.size()) * 2)));
    }
    const size_t room = std::min<size_t>(out.size() - produced, std::numeric_limits<uInt>::max());
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
    zs.avail_out = static_cast<uInt>(room);
    const uInt chunk = static_cast<uInt>(std::min<size_t>(in_left, std::numeric_limits<uInt>::max()));
    zs.avail_in = chunk;
    rc = inflate(&zs, Z_NO_FLUSH);
    in_left -= chunk - zs.avail_in;
    produced += room - zs.avail_out;
    if (rc == Z_STREAM_END) break;
    if (rc == Z_BUF_ERROR && in_left == 0 && zs.avail_in == 0 && zs.avail_out != 0) {
      inflateEnd(&zs);
      fail(where, field, "truncated compressed stream");
    }
    if (rc != Z_OK && rc != Z_BUF_ERROR) {
      inflateEnd(&zs);
      fail(where, field, std::string("corrupt compressed stream (") + (zs.msg ? zs.msg : "zlib error") + ")");
    }
  }
  inflateEnd(&zs);
  out.resize(produced);
  if (expected_size >= 0 && static_cast<std::int64_t>(produced) != expected_size)
    fail(where, field, "decompressed " + std::to_string(produced) + " bytes, expected " +
                           std::to_string(expected_size));
  return out;
}

struct ZlibDeflater::Stream {
  z_stream zs{};
};

ZlibDeflater::ZlibDeflater(int level, bool rle, bool gzip) : stream_(std::make_unique<Stream>()) {
  if (deflateInit2(&stream_->zs, level, Z_DEFLATED, gzip ? 16 + MAX_WBITS : MAX_WBITS, 8,
                   rle ? Z_RLE : Z_DEFAULT_STRATEGY) != Z_OK)
    throw std::runtime_error("zlib: deflateInit2 failed");
}

ZlibDeflater::~ZlibDeflater() { deflateEnd(&stream_->zs); }

void ZlibDeflater::add(std::string_view raw, bool last) {
  if (finished_) throw std::logic_error("zlib: data added after the last block");
  z_stream& zs = stream_->zs;
  constexpr size_t kChunk = size_t{1} << 20;
  char buffer[1 << 16];
  size_t offset = 0;
  int rc = Z_OK;
  do {
    const size_t n = std::min(kChunk, raw.size() - offset);
    zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(raw.data() + offset));
    zs.avail_in = static_cast<uInt>(n);
    offset += n;
    const int flush = last && offset == raw.size() ? Z_FINISH : Z_NO_FLUSH;
    do {
      zs.next_out = reinterpret_cast<Bytef*>(buffer);
      zs.avail_out = sizeof buffer;
      rc = deflate(&zs, flush);
      if (rc == Z_STREAM_ERROR) throw std::runtime_error("zlib: deflate failed");
      out_.append(buffer, sizeof buffer - zs.avail_out);
    } while (zs.avail_out == 0);
  } while (offset < raw.size());
  if (last) {
    if (rc != Z_STREAM_END) throw std::runtime_error("zlib: deflate failed");
    finished_ = true;
  }
}

std::string ZlibDeflater::take() {
  if (!finished_) throw std::logic_error("zlib: stream taken before its last block");
  return std::move(out_);
}

static std::string deflate_with(std::string_view raw, int level, bool gzip) {
  ZlibDeflater d(level, false, gzip);
  d.reserve(raw.size() / 2 + 64);
  d.add(raw, true);
  return d.take();
}

std::string deflate_zlib(std::string_view raw, int level) { return deflate_with(raw, level, false); }
std::string deflate_gzip(std::string_view raw, int level) { return deflate_with(raw, level, true); }

}  // namespace endoproto
