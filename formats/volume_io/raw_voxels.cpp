#include "formats/volume_io/raw_voxels.hpp"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto {

int element_bytes(ElementType t) {
  switch (t) {
    case ElementType::UInt8:
    case ElementType::Int8: return 1;
    case ElementType::Int16:
    case ElementType::UInt16: return 2;
    case ElementType::Int32:
    case ElementType::UInt32:
    case ElementType::Float32: return 4;
    case ElementType::Float64: return 8;
  }
  return 0;
}

const char* element_type_name(ElementType t) {
  switch (t) {
    case ElementType::UInt8: return "uint8";
    case ElementType::Int8: return "int8";
    case ElementType::Int16: return "int16";
    case ElementType::UInt16: return "uint16";
    case ElementType::Int32: return "int32";
    case ElementType::UInt32: return "uint32";
    case ElementType::Float32: return "float32";
    case ElementType::Float64: return "float64";
  }
  return "?";
}

PixelType pixel_type_for(ElementType t) {
  switch (t) {
    case ElementType::UInt8: return PixelType::UInt8;
    case ElementType::Int8:
    case ElementType::Int16: return PixelType::Int16;
    case ElementType::UInt16: return PixelType::UInt16;
    default: return PixelType::Float32;
  }
}

ElementType element_type_of(PixelType t) {
  switch (t) {
    case PixelType::UInt8: return ElementType::UInt8;
    case PixelType::Int16: return ElementType::Int16;
    case PixelType::UInt16: return ElementType::UInt16;
    case PixelType::Float32: return ElementType::Float32;
  }
  return ElementType::Float32;
}

void validate_geometry(const ImageGeometry& g, std::string_view where, const ReadLimits& limits,
                       const GeometryFields& fields) {
  try {
    g.validate(where, limits);
  } catch (const FormatError& e) {
    std::string_view renamed = e.field();
    if (e.field() == "size") renamed = fields.size;
    else if (e.field() == "spacing") renamed = fields.spacing;
    else if (e.field() == "origin") renamed = fields.origin;
    else if (e.field() == "direction") renamed = fields.direction;
    // Keep the validator's explanation, drop its "where: field: " prefix.
    std::string_view what = e.what();
    const std::string prefix = std::string(where) + ": " + e.field() + ": ";
    if (what.substr(0, prefix.size()) == prefix) what.remove_prefix(prefix.size());
    fail(where, renamed, what);
  }
}

std::int64_t voxel_data_bytes(const ImageGeometry& g, int bytes_per_element, const ReadLimits& limits,
                              std::string_view where, std::string_view field) {
  const std::int64_t n = g.voxel_count();
  if (n < 0 || bytes_per_element <= 0 || n > limits.max_bytes / bytes_per_element)
    fail(where, field,
         std::to_string(n) + " voxels of " + std::to_string(bytes_per_element) +
             " bytes exceed the limit of " + std::to_string(limits.max_bytes) + " bytes");
  return n * bytes_per_element;
}

void require_bytes(std::string_view where, std::string_view field, std::int64_t expected,
                   std::int64_t found, std::string_view suffix) {
  if (found < expected)
    fail(where, field,
         "truncated: expected " + std::to_string(expected) + " bytes, found " + std::to_string(found) +
             std::string(suffix));
}

void require_inflatable(std::string_view where, std::string_view field, std::int64_t compressed_bytes,
                        std::int64_t expected_bytes) {
  // 1032:1 is deflate's ceiling (258-byte matches coded in 2 bits); the slack covers headers.
  constexpr std::int64_t kMaxRatio = 1032, kSlack = 4096;
  if (compressed_bytes < 0 || expected_bytes < 0) return;
  if (compressed_bytes > (std::numeric_limits<std::int64_t>::max() - kSlack) / kMaxRatio) return;
  if (expected_bytes > compressed_bytes * kMaxRatio + kSlack)
    fail(where, field,
         "truncated: " + std::to_string(compressed_bytes) + " compressed bytes cannot hold the " +
             std::to_string(expected_bytes) + " bytes the header declares");
}

namespace {

template <class T>
T load(const char* p, bool swap) {
  using U = std::conditional_t<sizeof(T) == 1, std::uint8_t,
            std::conditional_t<sizeof(T) == 2, std::uint16_t,
            std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;
  U u;
  std::memcpy(&u, p, sizeof u);
  if (swap) {
    if constexpr (sizeof(U) == 2) u = __builtin_bswap16(u);
    else if constexpr (sizeof(U) == 4) u = __builtin_bswap32(u);
    else if constexpr (sizeof(U) == 8) u = __builtin_bswap64(u);
  }
  T t;
  std::memcpy(&t, &u, sizeof t);
  return t;
}

template <class File, class Out>
void convert_into(std::vector<Out>& out, const char* data, bool swap) {
  for (size_t n = 0; n < out.size(); ++n) out[n] = static_cast<Out>(load<File>(data + n * sizeof(File), swap));
}

template <class File>
void decode_into(Volume& v, const char* data, bool swap) {
  std::visit([&](auto& out) { convert_into<File>(out, data, swap); }, v.voxels);
}

}  // namespace

Volume decode_voxels(const ImageGeometry& g, std::string_view data, ElementType type, bool big_endian,
                     std::string_view where, std::string_view field) {
  const std::int64_t need = g.voxel_count() * element_bytes(type);
  require_bytes(where, field, need, static_cast<std::int64_t>(data.size()));
  Volume v = make_volume(g, pixel_type_for(type));
  const bool swap = big_endian != (std::endian::native == std::endian::big);
  const char* p = data.data();
  switch (type) {
    case ElementType::UInt8: decode_into<std::uint8_t>(v, p, swap); break;
    case ElementType::Int8: decode_into<std::int8_t>(v, p, swap); break;
    case ElementType::Int16: decode_into<std::int16_t>(v, p, swap); break;
    case ElementType::UInt16: decode_into<std::uint16_t>(v, p, swap); break;
    case ElementType::Int32: decode_into<std::int32_t>(v, p, swap); break;
    case ElementType::UInt32: decode_into<std::uint32_t>(v, p, swap); break;
    case ElementType::Float32: decode_into<float>(v, p, swap); break;
    case ElementType::Float64: decode_into<double>(v, p, swap); break;
  }
  return v;
}

bool stored_as_is(ElementType type, bool big_endian) {
  if (element_type_of(pixel_type_for(type)) != type) return false;  // widened on reading
  return element_bytes(type) == 1 || big_endian == (std::endian::native == std::endian::big);
}

Volume read_voxels_in_place(const ImageGeometry& g, ElementType type, const std::filesystem::path& path,
                            std::int64_t start, std::int64_t file_size, std::int64_t skip,
                            std::string_view skip_field, std::string_view where, std::string_view suffix) {
  const std::int64_t need = g.voxel_count() * element_bytes(type);
  const std::int64_t present = file_size - start;
  if (skip == -1) {
    require_bytes(where, "data", need, present, suffix);
    skip = present - need;
  } else if (skip > present) {
    fail(where, skip_field, std::to_string(skip) + " bytes exceed the data" + std::string(suffix));
  }
  require_bytes(where, "data", need, present - skip, suffix);
  Volume v = make_volume(g, pixel_type_for(type));
  std::visit([&](auto& out) { read_file_range(path, start + skip, out.data(), need); }, v.voxels);
  return v;
}

Volume decode_ascii_voxels(const ImageGeometry& g, std::string_view text, ElementType type,
                           std::string_view where, std::string_view field) {
  // Each value takes a digit and a separator (the last one no separator): a short text is
  // refused before the voxel buffer is allocated.
  const std::int64_t n = g.voxel_count();
  if (static_cast<std::int64_t>(text.size()) < 2 * n - 1)
    fail(where, field, "truncated: " + std::to_string(n) + " values cannot fit in " + std::to_string(text.size()) +
                           " bytes of text");
  Volume v = make_volume(g, pixel_type_for(type));
  double lo = -std::numeric_limits<double>::infinity(), hi = std::numeric_limits<double>::infinity();
  switch (type) {
    case ElementType::UInt8: lo = 0; hi = 255; break;
    case ElementType::Int8: lo = -128; hi = 127; break;
    case ElementType::Int16: lo = -32768; hi = 32767; break;
    case ElementType::UInt16: lo = 0; hi = 65535; break;
    case ElementType::Int32: lo = -2147483648.0; hi = 2147483647.0; break;
    case ElementType::UInt32: lo = 0; hi = 4294967295.0; break;
    default: break;
  }
  const bool integral = type != ElementType::Float32 && type != ElementType::Float64;
  size_t pos = 0;
  std::int64_t count = 0;
  std::visit(
      [&](auto& out) {
        using T = typename std::decay_t<decltype(out)>::value_type;
        while (count < n) {
          // NRRD ascii data may separate values by commas as well as whitespace.
          while (pos < text.size() && (std::isspace(static_cast<unsigned char>(text[pos])) || text[pos] == ','))
            ++pos;
          if (pos == text.size()) break;
          size_t end = pos;
          while (end < text.size() && !std::isspace(static_cast<unsigned char>(text[end])) && text[end] != ',')
            ++end;
          const std::string_view token = text.substr(pos, end - pos);
          const auto x = parse_double(token);
          if (!x) fail(where, field, "value " + std::to_string(count) + " " + quote(token) + " is not a number");
          if (integral && (!(*x >= lo && *x <= hi) || *x != std::floor(*x)))
            fail(where, field, "value " + std::to_string(count) + " " + quote(token) + " does not fit " +
                                   element_type_name(type));
          out[static_cast<size_t>(count)] = static_cast<T>(*x);
          ++count;
          pos = end;
        }
      },
      v.voxels);
  if (count < n)
    fail(where, field, "truncated: expected " + std::to_string(n) + " values, found " + std::to_string(count));
  return v;
}

void apply_linear_scaling(Volume& v, double slope, double intercept) {
  std::vector<float> out = std::visit(
      [&](const auto& in) {
        std::vector<float> r(in.size());
        for (size_t n = 0; n < in.size(); ++n) r[n] = static_cast<float>(double(in[n]) * slope + intercept);
        return r;
      },
      v.voxels);
  v.voxels = std::move(out);
}

std::string encode_voxels_le(const Volume& v) {
  return std::visit(
      [](const auto& in) {
        using T = typename std::decay_t<decltype(in)>::value_type;
        std::string out(in.size() * sizeof(T), '\0');
        if (!in.empty()) std::memcpy(out.data(), in.data(), out.size());
        if constexpr (sizeof(T) > 1) {
          if (std::endian::native == std::endian::big) {
            for (size_t n = 0; n < in.size(); ++n) {
              const T t = load<T>(out.data() + n * sizeof(T), true);
              std::memcpy(out.data() + n * sizeof(T), &t, sizeof(T));
            }
          }
        }
        return out;
      },
      v.voxels);
}

std::string_view voxel_bytes_le(const Volume& v, std::string& swapped) {
  if constexpr (std::endian::native == std::endian::little) {
    return std::visit(
        [](const auto& in) {
          using T = typename std::decay_t<decltype(in)>::value_type;
          return std::string_view(reinterpret_cast<const char*>(in.data()), in.size() * sizeof(T));
        },
        v.voxels);
  }
  swapped = encode_voxels_le(v);
  return swapped;
}

std::string inflate_prefix(std::string_view compressed, std::int64_t max_out, std::string_view where,
                           std::string_view field) {
  std::string out;
  if (max_out <= 0) return out;
  const size_t cap = static_cast<size_t>(max_out);
  out.resize(std::min(cap, std::max<size_t>(compressed.size() * 4, size_t{1} << 16)));
  z_stream zs{};
  // 32 + MAX_WBITS: zlib or gzip header, detected.
  if (inflateInit2(&zs, 32 + MAX_WBITS) != Z_OK) fail(where, field, "cannot initialise zlib");
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(compressed.data()));
  size_t in_left = compressed.size();
  size_t produced = 0;
  while (produced < cap) {
    if (produced == out.size()) out.resize(std::min(cap, out.size() * 2));
    const size_t room = std::min<size_t>(out.size() - produced, std::numeric_limits<uInt>::max());
    const uInt chunk = static_cast<uInt>(std::min<size_t>(in_left, std::numeric_limits<uInt>::max()));
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
    zs.avail_out = static_cast<uInt>(room);
    zs.avail_in = chunk;
    const int rc = inflate(&zs, Z_NO_FLUSH);
    in_left -= chunk - zs.avail_in;
    produced += room - zs.avail_out;
    if (rc == Z_STREAM_END) break;
    if (rc == Z_BUF_ERROR && in_left == 0 && produced < out.size()) {
      inflateEnd(&zs);
      fail(where, field, "compressed stream cut short after " + std::to_string(produced) + " bytes");
    }
    if (rc != Z_OK && rc != Z_BUF_ERROR) {
      const std::string msg = zs.msg ? zs.msg : "zlib error";
      inflateEnd(&zs);
      fail(where, field, "corrupt compressed stream (" + msg + ")");
    }
  }
  inflateEnd(&zs);
  out.resize(produced);
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

std::vector<std::string_view> split_whitespace(std::string_view s) {
  std::vector<std::string_view> out;
  size_t pos = 0;
  while (pos < s.size()) {
    while (pos < s.size() && std::isspace(static_cast<unsigned char>(s[pos]))) ++pos;
    size_t end = pos;
    while (end < s.size() && !std::isspace(static_cast<unsigned char>(s[end]))) ++end;
    if (end > pos) out.push_back(s.substr(pos, end - pos));
    pos = end;
  }
  return out;
}

std::optional<double> parse_double(std::string_view token) {
  if (token.empty()) return std::nullopt;
  if (token.front() == '+') token.remove_prefix(1);
  double x = 0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), x);
  if (ec != std::errc() || ptr != token.data() + token.size()) return std::nullopt;
  return x;
}

std::optional<std::int64_t> parse_int(std::string_view token) {
  if (token.empty()) return std::nullopt;
  if (token.front() == '+') token.remove_prefix(1);
  std::int64_t x = 0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), x);
  if (ec != std::errc() || ptr != token.data() + token.size()) return std::nullopt;
  return x;
}

std::vector<double> parse_doubles(std::string_view text, size_t count, std::string_view where,
                                  std::string_view field) {
  const auto tokens = split_whitespace(text);
  if (tokens.size() != count)
    fail(where, field, "expected " + std::to_string(count) + " numbers, found " + std::to_string(tokens.size()));
  std::vector<double> out;
  for (const auto t : tokens) {
    const auto x = parse_double(t);
    if (!x) fail(where, field, quote(t) + " is not a number");
    out.push_back(*x);
  }
  return out;
}

std::vector<std::int64_t> parse_ints(std::string_view text, size_t count, std::string_view where,
                                     std::string_view field) {
  const auto tokens = split_whitespace(text);
  if (tokens.size() != count)
    fail(where, field, "expected " + std::to_string(count) + " integers, found " + std::to_string(tokens.size()));
  std::vector<std::int64_t> out;
  for (const auto t : tokens) {
    const auto x = parse_int(t);
    if (!x) fail(where, field, quote(t) + " is not an integer in range");
    out.push_back(*x);
  }
  return out;
}

std::string quote(std::string_view text) {
  std::string s;
  s.reserve(text.size() + 2);
  s += '\'';
  s += text;
  s += '\'';
  return s;
}

std::string format_double(double x) {
  if (x == 0.0) return "0";  // also turns -0 into 0
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  if (ec != std::errc()) return std::to_string(x);
  return std::string(buf, ptr);
}

}  // namespace endoproto
