// VTK XML PolyData (.vtp) reader and writer.
//
// Binary data layout (VTK's "vtkXMLDataHeader"): an uncompressed array is a header word holding
// its byte count, then the bytes; a compressed one is the words [nblocks, block size, size of
// the last partial block (0: the last block is full), compressed size of each block], then the
// zlib streams of the blocks. Header words are UInt32 or UInt64 (header_type), in the file's
// byte order, like the data.
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string_view>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/vtk/base64.hpp"
#include "formats/vtk/polydata.hpp"
#include "formats/vtk/xml_lite.hpp"
#include "formats/zlib_codec.hpp"

namespace endoproto::vtk {

namespace {

using std::int64_t;
using std::uint64_t;

enum class Scalar { Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float32, Float64 };

constexpr std::pair<std::string_view, Scalar> kScalarNames[] = {
    {"Int8", Scalar::Int8},       {"UInt8", Scalar::UInt8},     {"Int16", Scalar::Int16},
    {"UInt16", Scalar::UInt16},   {"Int32", Scalar::Int32},     {"UInt32", Scalar::UInt32},
    {"Int64", Scalar::Int64},     {"UInt64", Scalar::UInt64},   {"Float32", Scalar::Float32},
    {"Float64", Scalar::Float64},
};

std::string_view scalar_name(Scalar s) {
  for (const auto& [name, value] : kScalarNames)
    if (value == s) return name;
  return "?";
}

int scalar_size(Scalar s) {
  switch (s) {
    case Scalar::Int8: case Scalar::UInt8: return 1;
    case Scalar::Int16: case Scalar::UInt16: return 2;
    case Scalar::Int32: case Scalar::UInt32: case Scalar::Float32: return 4;
    default: return 8;
  }
}

bool is_float(Scalar s) { return s == Scalar::Float32 || s == Scalar::Float64; }

// Largest-magnitude values an integer type can hold, as doubles (exact for all but 64-bit ends).
std::pair<double, double> integer_range(Scalar s) {
  switch (s) {
    case Scalar::Int8: return {-128.0, 127.0};
    case Scalar::UInt8: return {0.0, 255.0};
    case Scalar::Int16: return {-32768.0, 32767.0};
    case Scalar::UInt16: return {0.0, 65535.0};
    case Scalar::Int32: return {-2147483648.0, 2147483647.0};
    case Scalar::UInt32: return {0.0, 4294967295.0};
    // Doubles beyond 2^63 (2^64) do not convert; the bounds below are exclusive of them.
    case Scalar::Int64: return {-9223372036854775808.0, 9223372036854774784.0};
    case Scalar::UInt64: return {0.0, 18446744073709549568.0};
    default: return {0.0, 0.0};
  }
}

bool checked_mul(int64_t a, int64_t b, int64_t& out) { return !__builtin_mul_overflow(a, b, &out); }

std::string str(uint64_t v) { return std::to_string(v); }

// ---------------------------------------------------------------------------------------------
// Reading

struct Context {
  std::string where;
  ReadLimits limits;
  std::string_view source;
  bool big_endian = false;
  int header_bytes = 4;
  bool compressed = false;
  std::optional<std::size_t> appended_offset;
  bool appended_base64 = false;
};

[[noreturn]] void failf(const Context& c, const std::string& field, const std::string& what) {
  fail(c.where, field, what);
}

uint64_t load_uint(const char* p, int bytes, bool big_endian) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) {
    const uint64_t b = static_cast<unsigned char>(p[big_endian ? i : bytes - 1 - i]);
    v = (v << 8) | b;
  }
  return v;
}

// Sequential bytes of one binary array: raw appended bytes, or base64 text decoded on demand.
class ByteStream {
 public:
  static ByteStream raw(std::string_view bytes) {
    ByteStream s;
    s.raw_ = bytes;
    return s;
  }
  static ByteStream base64(std::string_view text) {
    ByteStream s;
    s.is_base64_ = true;
    s.decoder_ = Base64Decoder(text);
    return s;
  }

  std::size_t max_remaining() const { return is_base64_ ? decoder_.max_remaining() : raw_.size() - raw_pos_; }

  // The next n bytes, valid until the next call.
  std::string_view take(std::size_t n, const Context& c, const std::string& field) {
    if (n > max_remaining())
      failf(c, field, "needs " + str(n) + " more bytes, only " + str(max_remaining()) + " present");
    if (!is_base64_) {
      const std::string_view out = raw_.substr(raw_pos_, n);
      raw_pos_ += n;
      return out;
    }
    if (!decoder_.fill(n)) failf(c, field, decoder_.error());
    const std::string_view out = decoder_.available().substr(0, n);
    decoder_.consume(n);
    return out;
  }

  uint64_t take_word(const Context& c, const std::string& field) {
    return load_uint(take(static_cast<std::size_t>(c.header_bytes), c, field).data(), c.header_bytes,
                     c.big_endian);
  }

 private:
  ByteStream() : decoder_(std::string_view{}) {}
  bool is_base64_ = false;
  std::string_view raw_;
  std::size_t raw_pos_ = 0;
  Base64Decoder decoder_;
};

// zlib's deflate cannot expand data by more than about 1032:1; a block header claiming more is
// corrupt, and refusing it keeps a hostile header from committing memory.
constexpr uint64_t kMaxInflateRatio = 1032;

std::string read_payload(ByteStream& s, const Context& c, const std::string& field) {
  if (!c.compressed) {
    const uint64_t n = s.take_word(c, field + " header");
    if (n > static_cast<uint64_t>(c.limits.max_bytes))
      failf(c, field, "declares " + str(n) + " bytes, above the limit of " + str(c.limits.max_bytes));
    if (n > s.max_remaining())
      failf(c, field, "declares " + str(n) + " bytes, only " + str(s.max_remaining()) + " present");
    return std::string(s.take(static_cast<std::size_t>(n), c, field));
  }
  const std::string hfield = field + " compression header";
  const uint64_t nblocks = s.take_word(c, hfield);
  if (nblocks > s.max_remaining() / static_cast<uint64_t>(c.header_bytes))
    failf(c, hfield, "declares " + str(nblocks) + " blocks, only " + str(s.max_remaining()) + " bytes present");
  const uint64_t block_size = s.take_word(c, hfield);
  const uint64_t last_size = s.take_word(c, hfield);
  std::vector<uint64_t> csize(static_cast<std::size_t>(nblocks));
  uint64_t total_compressed = 0;
  for (auto& v : csize) {
    v = s.take_word(c, hfield);
    if (v > s.max_remaining() - std::min<uint64_t>(total_compressed, s.max_remaining()))
      failf(c, hfield, "compressed block sizes add up to more than the " + str(s.max_remaining()) +
                           " bytes present");
    total_compressed += v;
  }
  if (last_size > block_size)
    failf(c, hfield, "last block of " + str(last_size) + " bytes exceeds the block size " + str(block_size));
  if (nblocks > 0 && block_size == 0) failf(c, hfield, "block size 0");
  if (nblocks > 0 && block_size > static_cast<uint64_t>(c.limits.max_bytes) / nblocks)
    failf(c, hfield, str(nblocks) + " blocks of " + str(block_size) + " bytes exceed the limit of " +
                         str(c.limits.max_bytes) + " bytes");
  std::string out;
  for (uint64_t b = 0; b < nblocks; ++b) {
    const uint64_t raw_size = (b + 1 == nblocks && last_size != 0) ? last_size : block_size;
    const std::string bfield = field + " block " + str(b);
    if (raw_size > csize[b] * kMaxInflateRatio + 1024)
      failf(c, bfield, str(csize[b]) + " compressed bytes cannot hold " + str(raw_size) + " bytes");
    const std::string_view z = s.take(static_cast<std::size_t>(csize[b]), c, bfield);
    out += inflate_bytes(z, static_cast<int64_t>(raw_size), c.limits.max_bytes, c.where, bfield);
  }
  return out;
}

std::optional<Scalar> parse_scalar(std::string_view name, int header_bytes) {
  for (const auto& [n, value] : kScalarNames)
    if (n == name) return value;
  // Older writers name the id type; its width followed the header word's.
  if (name == "vtkIdType") return header_bytes == 8 ? Scalar::Int64 : Scalar::Int32;
  return std::nullopt;
}

int64_t parse_count(const XmlElement& e, std::string_view key, const Context& c, const std::string& field,
                    int64_t fallback, int64_t max) {
  const std::string* v = e.attribute(key);
  if (!v) return fallback;
  int64_t n = 0;
  const auto [p, ec] = std::from_chars(v->data(), v->data() + v->size(), n);
  if (ec != std::errc{} || p != v->data() + v->size() || n < 0)
    failf(c, field, std::string(key) + " \"" + *v + "\" is not a non-negative integer");
  if (n > max) failf(c, field, std::string(key) + " " + *v + " exceeds the limit of " + std::to_string(max));
  return n;
}

// The element's character data as one view (joined into `storage` when split by children).
std::string_view element_text(const XmlElement& e, std::string& storage) {
  if (e.text.size() == 1) return e.text.front();
  storage.clear();
  for (auto t : e.text) storage += t;
  return storage;
}

template <class Out>
bool convert_value(double v, Out& out) {
  if constexpr (std::is_same_v<Out, double>) {
    out = v;
    return true;
  } else {
    if (!(v >= -9223372036854775808.0 && v < 9223372036854775808.0) || v != std::floor(v)) return false;
    out = static_cast<int64_t>(v);
    return true;
  }
}

template <class T>
T load(const char* p, bool swap) {
  T v;
  if (!swap) {
    std::memcpy(&v, p, sizeof(T));
  } else {
    char b[sizeof(T)];
    for (std::size_t i = 0; i < sizeof(T); ++i) b[i] = p[sizeof(T) - 1 - i];
    std::memcpy(&v, b, sizeof(T));
  }
  return v;
}

template <class Out>
std::vector<Out> decode_binary(std::string_view bytes, Scalar type, const Context& c, const std::string& field) {
  const bool swap = c.big_endian != (std::endian::native == std::endian::big);
  const std::size_t size = static_cast<std::size_t>(scalar_size(type));
  const std::size_t n = bytes.size() / size;
  std::vector<Out> out(n);
  const char* p = bytes.data();
  for (std::size_t i = 0; i < n; ++i, p += size) {
    Out& o = out[i];
    bool ok = true;
    switch (type) {
      case Scalar::Int8: o = static_cast<Out>(load<std::int8_t>(p, false)); break;
      case Scalar::UInt8: o = static_cast<Out>(load<std::uint8_t>(p, false)); break;
      case Scalar::Int16: o = static_cast<Out>(load<std::int16_t>(p, swap)); break;
      case Scalar::UInt16: o = static_cast<Out>(load<std::uint16_t>(p, swap)); break;
      case Scalar::Int32: o = static_cast<Out>(load<std::int32_t>(p, swap)); break;
      case Scalar::UInt32: o = static_cast<Out>(load<std::uint32_t>(p, swap)); break;
      case Scalar::Int64: o = static_cast<Out>(load<std::int64_t>(p, swap)); break;
      case Scalar::UInt64: {
        const uint64_t u = load<std::uint64_t>(p, swap);
        if constexpr (std::is_same_v<Out, double>) {
          o = static_cast<double>(u);
        } else {
          ok = u <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max());
          o = static_cast<int64_t>(u);
        }
        break;
      }
      case Scalar::Float32: ok = convert_value(static_cast<double>(load<float>(p, swap)), o); break;
      case Scalar::Float64: ok = convert_value(load<double>(p, swap), o); break;
    }
    if (!ok) failf(c, field, "value " + std::to_string(i) + " is not a valid index");
  }
  return out;
}

struct ArrayInfo {
  Scalar type = Scalar::Float64;
  int components = 1;
};

// The values of a DataArray (any format), as doubles or as 64-bit integers. `expected` is the
// value count the file's structure demands (nullopt: whatever the array holds).
template <class Out>
std::vector<Out> read_values(const XmlElement& e, const ArrayInfo& info, const Context& c,
                             const std::string& field, std::optional<int64_t> expected) {
  const std::string* format = e.attribute("format");
  const std::string fmt = format ? *format : "ascii";
  std::vector<Out> out;
  if (fmt == "ascii") {
    std::string storage;
    const std::string_view text = element_text(e, storage);
    std::size_t i = 0;
    while (true) {
      while (i < text.size() && (text[i] == ' ' || text[i] == '\t' || text[i] == '\n' || text[i] == '\r')) ++i;
      if (i >= text.size()) break;
      std::size_t j = i;
      while (j < text.size() && !(text[j] == ' ' || text[j] == '\t' || text[j] == '\n' || text[j] == '\r')) ++j;
      const std::string_view token = text.substr(i, j - i);
      if (expected && static_cast<int64_t>(out.size()) >= *expected)
        failf(c, field, "more than the " + std::to_string(*expected) + " values expected");
      double v = 0;
      Out o{};
      bool ok;
      if constexpr (std::is_same_v<Out, int64_t>) {
        const auto [p, ec] = std::from_chars(token.data(), token.data() + token.size(), o);
        ok = ec == std::errc{} && p == token.data() + token.size();
        if (!ok && is_float(info.type)) {
          const auto [p2, ec2] = std::from_chars(token.data(), token.data() + token.size(), v);
          ok = ec2 == std::errc{} && p2 == token.data() + token.size() && convert_value(v, o);
        }
      } else {
        const auto [p, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
        ok = (ec == std::errc{} || ec == std::errc::result_out_of_range) && p == token.data() + token.size();
        o = v;
      }
      if (!ok)
        failf(c, field, "value " + std::to_string(out.size()) + " \"" + std::string(token.substr(0, 40)) +
                            "\" is not a number");
      out.push_back(o);
      i = j;
    }
  } else if (fmt == "binary" || fmt == "appended") {
    std::string storage;
    std::optional<ByteStream> stream;
    if (fmt == "binary") {
      stream = ByteStream::base64(element_text(e, storage));
    } else {
      if (!c.appended_offset) failf(c, field, "format=\"appended\" but the file has no <AppendedData>");
      const int64_t offset = parse_count(e, "offset", c, field, -1, std::numeric_limits<int64_t>::max());
      if (offset < 0) failf(c, field, "appended array without an offset");
      const std::string_view appended = c.source.substr(*c.appended_offset);
      if (static_cast<uint64_t>(offset) > appended.size())
        failf(c, field, "offset " + std::to_string(offset) + " beyond the " + str(appended.size()) +
                            " bytes of <AppendedData>");
      const std::string_view at = appended.substr(static_cast<std::size_t>(offset));
      stream = c.appended_base64 ? ByteStream::base64(at) : ByteStream::raw(at);
    }
    const std::string bytes = read_payload(*stream, c, field);
    const auto size = static_cast<std::size_t>(scalar_size(info.type));
    if (bytes.size() % size != 0)
      failf(c, field, str(bytes.size()) + " bytes are not a whole number of " +
                          std::string(scalar_name(info.type)) + " values");
    if (expected && bytes.size() / size != static_cast<uint64_t>(*expected))
      failf(c, field, "holds " + str(bytes.size() / size) + " values, expected " + std::to_string(*expected));
    out = decode_binary<Out>(bytes, info.type, c, field);
  } else {
    failf(c, field, "unknown format \"" + fmt + "\"");
  }
  if (expected && static_cast<int64_t>(out.size()) != *expected)
    failf(c, field, "holds " + str(out.size()) + " values, expected " + std::to_string(*expected));
  return out;
}

ArrayInfo array_info(const XmlElement& e, const Context& c, const std::string& field) {
  ArrayInfo info;
  const std::string* type = e.attribute("type");
  if (!type) failf(c, field, "no type attribute");
  const auto s = parse_scalar(*type, c.header_bytes);
  if (!s) failf(c, field, "type \"" + *type + "\" is not a supported numeric type");
  info.type = *s;
  info.components = static_cast<int>(parse_count(e, "NumberOfComponents", c, field, 1, 1 << 20));
  if (info.components < 1) failf(c, field, "NumberOfComponents 0");
  return info;
}

std::vector<std::string> read_strings(const XmlElement& e, const Context& c, const std::string& field) {
  std::vector<std::string> out;
  const std::string* format = e.attribute("format");
  std::string bytes;
  if (format && *format != "ascii") {
    // Element bytes of a string array: one header, then the characters with NUL terminators.
    ArrayInfo info;
    info.type = Scalar::UInt8;
    const auto chars = read_values<double>(e, info, c, field, std::nullopt);
    for (double v : chars) bytes += static_cast<char>(static_cast<unsigned char>(v));
  } else {
    ArrayInfo info;
    info.type = Scalar::Int64;
    for (int64_t v : read_values<int64_t>(e, info, c, field, std::nullopt)) {
      if (v < 0 || v > 255) failf(c, field, "character code " + std::to_string(v) + " out of range");
      bytes += static_cast<char>(static_cast<unsigned char>(v));
    }
  }
  std::string current;
  for (char ch : bytes) {
    if (ch == '\0') {
      out.push_back(std::move(current));
      current.clear();
    } else {
      current += ch;
    }
  }
  if (!current.empty()) out.push_back(std::move(current));
  return out;
}

std::string array_name(const XmlElement& e, std::size_t index) {
  const std::string* name = e.attribute("Name");
  return name ? *name : "Array" + std::to_string(index);
}

// Arrays of a PointData/CellData/FieldData element. `tuples` < 0: taken from NumberOfTuples.
std::map<std::string, DataArray> read_arrays(const XmlDocument& doc, const XmlElement* section,
                                             const Context& c, const std::string& prefix, int64_t tuples,
                                             std::map<std::string, std::vector<std::string>>* strings) {
  std::map<std::string, DataArray> out;
  if (!section) return out;
  std::size_t index = 0;
  for (std::size_t ci : section->children) {
    const XmlElement& e = doc.elements[ci];
    if (e.name != "DataArray" && e.name != "Array") continue;
    const std::string name = array_name(e, index++);
    const std::string field = prefix + " " + name;
    const std::string* type = e.attribute("type");
    if (type && *type == "String") {
      if (strings) (*strings)[name] = read_strings(e, c, field);
      continue;
    }
    const ArrayInfo info = array_info(e, c, field);
    std::optional<int64_t> expected;
    int64_t t = tuples;
    if (t < 0) t = parse_count(e, "NumberOfTuples", c, field, -1, c.limits.max_elements);
    if (t >= 0) {
      int64_t n = 0;
      if (!checked_mul(t, info.components, n)) failf(c, field, "tuple count overflows");
      expected = n;
    }
    DataArray a;
    a.components = info.components;
    a.type = std::string(scalar_name(info.type));
    a.values = read_values<double>(e, info, c, field, expected);
    if (a.values.size() % static_cast<std::size_t>(a.components) != 0)
      failf(c, field, str(a.values.size()) + " values are not a whole number of " +
                          std::to_string(a.components) + "-component tuples");
    out[name] = std::move(a);
  }
  return out;
}

struct CellSection {
  std::vector<int64_t> offsets;       // end offsets, one per cell
  std::vector<int64_t> connectivity;  // point indices
  std::size_t cells() const { return offsets.size(); }
  std::size_t begin(std::size_t i) const { return i == 0 ? 0 : static_cast<std::size_t>(offsets[i - 1]); }
  std::size_t end(std::size_t i) const { return static_cast<std::size_t>(offsets[i]); }
};

const XmlElement* named_array(const XmlDocument& doc, const XmlElement& section, std::string_view name) {
  for (std::size_t ci : section.children) {
    const XmlElement& e = doc.elements[ci];
    if (e.name != "DataArray") continue;
    const std::string* n = e.attribute("Name");
    if (n && *n == name) return &e;
  }
  return nullptr;
}

CellSection read_cells(const XmlDocument& doc, const XmlElement& piece, std::string_view section_name,
                       int64_t count, int64_t points, const Context& c, const std::string& prefix) {
  CellSection cs;
  if (count == 0) return cs;
  const std::string field = prefix + std::string(section_name);
  const XmlElement* section = doc.child(piece, section_name);
  if (!section) failf(c, field, "missing, though the Piece declares " + std::to_string(count) + " cells");
  const XmlElement* off = named_array(doc, *section, "offsets");
  const XmlElement* con = named_array(doc, *section, "connectivity");
  if (!off) failf(c, field + " offsets", "missing");
  if (!con) failf(c, field + " connectivity", "missing");
  cs.offsets = read_values<int64_t>(*off, array_info(*off, c, field + " offsets"), c, field + " offsets", count);
  int64_t previous = 0;
  for (std::size_t i = 0; i < cs.offsets.size(); ++i) {
    if (cs.offsets[i] < previous)
      failf(c, field + " offsets",
            "offset " + std::to_string(i) + " (" + std::to_string(cs.offsets[i]) + ") is less than the previous one (" +
                std::to_string(previous) + ")");
    previous = cs.offsets[i];
  }
  if (previous / 16 > c.limits.max_elements)
    failf(c, field + " offsets", "connectivity of " + std::to_string(previous) + " entries exceeds the limit");
  cs.connectivity =
      read_values<int64_t>(*con, array_info(*con, c, field + " connectivity"), c, field + " connectivity", previous);
  for (std::size_t i = 0; i < cs.connectivity.size(); ++i)
    if (cs.connectivity[i] < 0 || cs.connectivity[i] >= points)
      failf(c, field + " connectivity",
            "entry " + std::to_string(i) + " refers to point " + std::to_string(cs.connectivity[i]) + " of " +
                std::to_string(points));
  return cs;
}

struct Piece {
  int64_t points_base = 0;
  std::vector<Eigen::Vector3d> points;
  std::vector<std::vector<int64_t>> lines, polys;
  std::map<std::string, DataArray> point_data;
  // Cell tuples already split and reordered: those of lines, those of polys (strip triangles
  // last, each repeating its strip's tuple).
  std::map<std::string, DataArray> line_data, poly_data;
  std::string point_normals;
};

DataArray pick_tuples(const DataArray& a, const std::vector<int64_t>& tuples) {
  DataArray out;
  out.components = a.components;
  out.type = a.type;
  const auto k = static_cast<std::size_t>(a.components);
  out.values.reserve(tuples.size() * k);
  for (int64_t t : tuples)
    out.values.insert(out.values.end(), a.values.begin() + static_cast<std::ptrdiff_t>(t * a.components),
                      a.values.begin() + static_cast<std::ptrdiff_t>((t + 1) * a.components));
  return out;
}

Piece read_piece(const XmlDocument& doc, const XmlElement& pe, const Context& c, std::size_t index,
                 int64_t points_so_far) {
  const std::string prefix = "Piece " + std::to_string(index) + " ";
  Piece p;
  const int64_t max = c.limits.max_elements;
  const int64_t npoints = parse_count(pe, "NumberOfPoints", c, prefix + "NumberOfPoints", 0, max);
  if (npoints > max - points_so_far)
    failf(c, prefix + "NumberOfPoints", "total point count exceeds the limit of " + std::to_string(max));
  const int64_t nverts = parse_count(pe, "NumberOfVerts", c, prefix + "NumberOfVerts", 0, max);
  const int64_t nlines = parse_count(pe, "NumberOfLines", c, prefix + "NumberOfLines", 0, max);
  const int64_t nstrips = parse_count(pe, "NumberOfStrips", c, prefix + "NumberOfStrips", 0, max);
  const int64_t npolys = parse_count(pe, "NumberOfPolys", c, prefix + "NumberOfPolys", 0, max);
  const int64_t ncells = nverts + nlines + nstrips + npolys;  // each <= 2^62: no overflow
  if (ncells > max) failf(c, prefix + "cells", std::to_string(ncells) + " cells exceed the limit of " + std::to_string(max));

  if (npoints > 0) {
    const XmlElement* pts = doc.child(pe, "Points");
    const XmlElement* da = pts ? doc.child(*pts, "DataArray") : nullptr;
    if (!da) failf(c, prefix + "Points", "missing, though the Piece declares " + std::to_string(npoints) + " points");
    const ArrayInfo info = array_info(*da, c, prefix + "Points");
    if (info.components != 3)
      failf(c, prefix + "Points", "NumberOfComponents " + std::to_string(info.components) + ", expected 3");
    const auto v = read_values<double>(*da, info, c, prefix + "Points", npoints * 3);
    p.points.resize(static_cast<std::size_t>(npoints));
    for (std::size_t i = 0; i < p.points.size(); ++i) p.points[i] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
  }

  // Vertex cells are validated like the others, then dropped: PolyData keeps no verts.
  read_cells(doc, pe, "Verts", nverts, npoints, c, prefix);
  const CellSection lines = read_cells(doc, pe, "Lines", nlines, npoints, c, prefix);
  const CellSection strips = read_cells(doc, pe, "Strips", nstrips, npoints, c, prefix);
  const CellSection polys = read_cells(doc, pe, "Polys", npolys, npoints, c, prefix);

  std::vector<int64_t> line_tuples, poly_tuples;
  for (std::size_t i = 0; i < lines.cells(); ++i) {
    p.lines.emplace_back(lines.connectivity.begin() + static_cast<std::ptrdiff_t>(lines.begin(i)),
                         lines.connectivity.begin() + static_cast<std::ptrdiff_t>(lines.end(i)));
    line_tuples.push_back(nverts + static_cast<int64_t>(i));
  }
  for (std::size_t i = 0; i < polys.cells(); ++i) {
    p.polys.emplace_back(polys.connectivity.begin() + static_cast<std::ptrdiff_t>(polys.begin(i)),
                         polys.connectivity.begin() + static_cast<std::ptrdiff_t>(polys.end(i)));
    poly_tuples.push_back(nverts + nlines + nstrips + static_cast<int64_t>(i));
  }
  for (std::size_t i = 0; i < strips.cells(); ++i) {
    // Strip (p0 p1 p2 p3 ...) is triangles (p0 p1 p2), (p2 p1 p3), ...: every other one reversed
    // so that all keep the strip's orientation.
    const std::size_t b = strips.begin(i), e = strips.end(i);
    for (std::size_t k = b; k + 2 < e; ++k) {
      const auto& s = strips.connectivity;
      if ((k - b) % 2 == 0) p.polys.push_back({s[k], s[k + 1], s[k + 2]});
      else p.polys.push_back({s[k + 1], s[k], s[k + 2]});
      poly_tuples.push_back(nverts + nlines + static_cast<int64_t>(i));
    }
  }

  const XmlElement* pd = doc.child(pe, "PointData");
  p.point_data = read_arrays(doc, pd, c, prefix + "PointData", npoints, nullptr);
  if (pd)
    if (const std::string* n = pd->attribute("Normals")) p.point_normals = *n;
  for (auto& [name, a] : read_arrays(doc, doc.child(pe, "CellData"), c, prefix + "CellData", ncells, nullptr)) {
    p.line_data[name] = pick_tuples(a, line_tuples);
    p.poly_data[name] = pick_tuples(a, poly_tuples);
  }
  return p;
}

void append_values(DataArray& to, const DataArray& from) {
  to.values.insert(to.values.end(), from.values.begin(), from.values.end());
}

// Keeps only arrays that every piece has with the same component count, concatenated.
std::map<std::string, DataArray> merge_arrays(const std::vector<Piece>& pieces,
                                              std::map<std::string, DataArray> Piece::*first,
                                              std::map<std::string, DataArray> Piece::*second) {
  std::map<std::string, DataArray> out;
  if (pieces.empty()) return out;
  for (const auto& [name, a] : pieces.front().*first) {
    bool everywhere = true;
    for (const Piece& p : pieces) {
      for (auto member : {first, second}) {
        if (!member) continue;
        const auto it = (p.*member).find(name);
        if (it == (p.*member).end() || it->second.components != a.components) everywhere = false;
      }
    }
    if (!everywhere) continue;
    DataArray merged;
    merged.components = a.components;
    merged.type = a.type;
    for (auto member : {first, second}) {
      if (!member) continue;
      for (const Piece& p : pieces) append_values(merged, (p.*member).at(name));
    }
    out[name] = std::move(merged);
  }
  return out;
}

}  // namespace

PolyData read_vtp(const std::filesystem::path& path, const ReadLimits& limits) {
  Context c;
  c.where = path.string();
  c.limits = limits;
  const std::string bytes = read_file_bytes(path, limits.max_bytes);
  c.source = bytes;
  const XmlDocument doc = parse_xml(bytes, c.where);
  const XmlElement& root = doc.root();
  if (root.name != "VTKFile") failf(c, "VTKFile", "root element is <" + std::string(root.name) + ">");
  const std::string* type = root.attribute("type");
  if (!type || *type != "PolyData")
    failf(c, "VTKFile type", "\"" + (type ? *type : std::string()) + "\", expected \"PolyData\"");
  if (const std::string* bo = root.attribute("byte_order")) {
    if (*bo == "BigEndian") c.big_endian = true;
    else if (*bo != "LittleEndian") failf(c, "byte_order", "\"" + *bo + "\" is neither LittleEndian nor BigEndian");
  }
  if (const std::string* ht = root.attribute("header_type")) {
    if (*ht == "UInt64") c.header_bytes = 8;
    else if (*ht != "UInt32") failf(c, "header_type", "\"" + *ht + "\" is neither UInt32 nor UInt64");
  }
  if (const std::string* comp = root.attribute("compressor")) {
    if (*comp == "vtkZLibDataCompressor") c.compressed = true;
    else if (!comp->empty()) failf(c, "compressor", "\"" + *comp + "\" is not supported (only vtkZLibDataCompressor)");
  }
  c.appended_offset = doc.appended_offset;
  if (const XmlElement* app = doc.child(root, "AppendedData")) {
    const std::string* enc = app->attribute("encoding");
    if (!enc || *enc == "base64") c.appended_base64 = true;
    else if (*enc != "raw") failf(c, "AppendedData encoding", "\"" + *enc + "\" is neither raw nor base64");
  }
  const XmlElement* poly = doc.child(root, "PolyData");
  if (!poly) failf(c, "PolyData", "no <PolyData> element");

  PolyData out;
  out.field_data = read_arrays(doc, doc.child(*poly, "FieldData"), c, "FieldData", -1, &out.field_strings);
  std::vector<Piece> pieces;
  int64_t total_points = 0;
  for (const XmlElement* pe : doc.children(*poly, "Piece")) {
    pieces.push_back(read_piece(doc, *pe, c, pieces.size(), total_points));
    pieces.back().points_base = total_points;
    total_points += static_cast<int64_t>(pieces.back().points.size());
    for (auto& [name, a] : read_arrays(doc, doc.child(*pe, "FieldData"), c, "Piece FieldData", -1, &out.field_strings))
      out.field_data.emplace(name, std::move(a));
  }
  for (const Piece& p : pieces) {
    out.points.insert(out.points.end(), p.points.begin(), p.points.end());
    for (const auto& l : p.lines) {
      out.lines.push_back(l);
      for (auto& i : out.lines.back()) i += p.points_base;
    }
  }
  for (const Piece& p : pieces) {
    for (const auto& f : p.polys) {
      out.polys.push_back(f);
      for (auto& i : out.polys.back()) i += p.points_base;
    }
  }
  out.point_data = merge_arrays(pieces, &Piece::point_data, nullptr);
  out.cell_data = merge_arrays(pieces, &Piece::line_data, &Piece::poly_data);
  if (!pieces.empty()) out.point_normals = pieces.front().point_normals;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Writing

namespace {

std::string xml_escape(std::string_view s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += ch;
    }
  }
  return out;
}

void append_number(std::string& out, double v) {
  char buf[32];
  // Shortest representation that parses back to the same double.
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void append_number(std::string& out, int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

template <class T>
void append_le(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

struct Writer {
  std::string where;
  VtpWriteOptions options;
  std::string xml;

  void header_word(std::string& out, uint64_t v, const std::string& field) const {
    if (options.header_uint64) {
      append_le<uint64_t>(out, v);
    } else {
      if (v > std::numeric_limits<std::uint32_t>::max())
        fail(where, field, str(v) + " bytes do not fit a UInt32 header; write with a UInt64 header");
      append_le<std::uint32_t>(out, static_cast<std::uint32_t>(v));
    }
  }

  // Base64 of header + bytes, compressed in VTK's 32 KiB blocks when asked.
  std::string encode_binary(const std::string& raw, const std::string& field) const {
    if (options.encoding == VtpWriteOptions::Encoding::Base64) {
      std::string all;
      header_word(all, raw.size(), field);
      all += raw;
      return base64_encode(all);
    }
    constexpr std::size_t kBlock = 32768;
    const std::size_t nblocks = (raw.size() + kBlock - 1) / kBlock;
    std::string blocks, header;
    std::vector<uint64_t> sizes;
    for (std::size_t b = 0; b < nblocks; ++b) {
      const std::string z = deflate_zlib(std::string_view(raw).substr(b * kBlock, kBlock));
      sizes.push_back(z.size());
      blocks += z;
    }
    header_word(header, nblocks, field);
    header_word(header, kBlock, field);
    header_word(header, raw.size() % kBlock, field);
    for (uint64_t s : sizes) header_word(header, s, field);
    // Two base64 runs, header then blocks, as VTK writes them.
    return base64_encode(header) + base64_encode(blocks);
  }

  void open_array(std::string_view element, std::string_view type, std::string_view name, int components,
                  std::optional<std::size_t> tuples, std::string_view indent) {
    xml += indent;
    xml += "<";
    xml += element;
    xml += " type=\"";
    xml += type;
    xml += "\" Name=\"" + xml_escape(name) + "\"";
    if (components != 1) xml += " NumberOfComponents=\"" + std::to_string(components) + "\"";
    if (tuples) xml += " NumberOfTuples=\"" + std::to_string(*tuples) + "\"";
    xml += options.encoding == VtpWriteOptions::Encoding::Ascii ? " format=\"ascii\">\n" : " format=\"binary\">\n";
  }

  void array_body(const std::string& ascii, const std::string& raw, const std::string& field,
                  std::string_view indent) {
    xml += indent;
    xml += "  ";
    if (options.encoding == VtpWriteOptions::Encoding::Ascii) xml += ascii;
    else xml += encode_binary(raw, field);
    xml += "\n";
  }

  void int64_array(std::string_view name, const std::vector<int64_t>& v, std::string_view indent) {
    open_array("DataArray", "Int64", name, 1, std::nullopt, indent);
    std::string ascii, raw;
    if (options.encoding == VtpWriteOptions::Encoding::Ascii) {
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (i) ascii += (i % 12 == 0) ? "\n  " : " ";
        append_number(ascii, v[i]);
      }
    } else {
      raw.reserve(v.size() * 8);
      for (int64_t x : v) append_le<int64_t>(raw, x);
    }
    array_body(ascii, raw, std::string(name), indent);
    xml += indent;
    xml += "</DataArray>\n";
  }

  // The integer type a hint asks for, when every value is an integer it can hold.
  static std::optional<Scalar> integer_type(const DataArray& a) {
    std::optional<Scalar> s;
    for (const auto& [name, value] : kScalarNames)
      if (name == a.type) s = value;
    if (!s || is_float(*s)) return std::nullopt;
    const auto [lo, hi] = integer_range(*s);
    for (double v : a.values)
      if (!(v >= lo && v <= hi) || v != std::floor(v)) return std::nullopt;
    return s;
  }

  void data_array(const std::string& name, const DataArray& a, std::optional<std::size_t> tuples,
                  std::string_view indent, const std::string& field) {
    const std::optional<Scalar> itype = integer_type(a);
    const Scalar type = itype ? *itype : Scalar::Float64;
    open_array("DataArray", scalar_name(type), name, a.components, tuples, indent);
    std::string ascii, raw;
    if (options.encoding == VtpWriteOptions::Encoding::Ascii) {
      for (std::size_t i = 0; i < a.values.size(); ++i) {
        if (i) ascii += (i % 9 == 0) ? "\n  " : " ";
        if (itype) append_number(ascii, static_cast<int64_t>(a.values[i]));
        else append_number(ascii, a.values[i]);
      }
    } else {
      raw.reserve(a.values.size() * static_cast<std::size_t>(scalar_size(type)));
      for (double v : a.values) {
        switch (type) {
          case Scalar::Int8: append_le<std::int8_t>(raw, static_cast<std::int8_t>(v)); break;
          case Scalar::UInt8: append_le<std::uint8_t>(raw, static_cast<std::uint8_t>(v)); break;
          case Scalar::Int16: append_le<std::int16_t>(raw, static_cast<std::int16_t>(v)); break;
          case Scalar::UInt16: append_le<std::uint16_t>(raw, static_cast<std::uint16_t>(v)); break;
          case Scalar::Int32: append_le<std::int32_t>(raw, static_cast<std::int32_t>(v)); break;
          case Scalar::UInt32: append_le<std::uint32_t>(raw, static_cast<std::uint32_t>(v)); break;
          case Scalar::Int64: append_le<std::int64_t>(raw, static_cast<std::int64_t>(v)); break;
          case Scalar::UInt64: append_le<std::uint64_t>(raw, static_cast<std::uint64_t>(v)); break;
          case Scalar::Float32: append_le<float>(raw, static_cast<float>(v)); break;
          case Scalar::Float64: append_le<double>(raw, v); break;
        }
      }
    }
    array_body(ascii, raw, field, indent);
    xml += indent;
    xml += "</DataArray>\n";
  }

  void string_array(const std::string& name, const std::vector<std::string>& values, std::string_view indent) {
    // Ascii form in every encoding: a format attribute is per array, and this keeps tags legible.
    const auto saved = options.encoding;
    options.encoding = VtpWriteOptions::Encoding::Ascii;
    open_array("Array", "String", name, 1, values.size(), indent);
    options.encoding = saved;
    xml += indent;
    xml += "  ";
    bool first = true;
    for (const std::string& s : values) {
      for (unsigned char ch : s) {
        if (!first) xml += ' ';
        first = false;
        xml += std::to_string(static_cast<int>(ch));
      }
      if (!first) xml += ' ';
      first = false;
      xml += '0';
    }
    xml += "\n";
    xml += indent;
    xml += "</Array>\n";
  }

  void cells(std::string_view section, const std::vector<std::vector<int64_t>>& cells) {
    std::vector<int64_t> connectivity, offsets;
    for (const auto& cell : cells) {
      connectivity.insert(connectivity.end(), cell.begin(), cell.end());
      offsets.push_back(static_cast<int64_t>(connectivity.size()));
    }
    xml += "      <";
    xml += section;
    xml += ">\n";
    int64_array("connectivity", connectivity, "        ");
    int64_array("offsets", offsets, "        ");
    xml += "      </";
    xml += section;
    xml += ">\n";
  }
};

void check_arrays(const std::string& where, const std::string& prefix, const std::map<std::string, DataArray>& arrays,
                  std::optional<std::size_t> tuples) {
  for (const auto& [name, a] : arrays) {
    if (a.components < 1) fail(where, prefix + " " + name, "components " + std::to_string(a.components));
    const auto k = static_cast<std::size_t>(a.components);
    if (a.values.size() % k != 0 || (tuples && a.values.size() != *tuples * k))
      fail(where, prefix + " " + name,
           std::to_string(a.values.size()) + " values for " + (tuples ? std::to_string(*tuples) : std::string("whole")) +
               " tuples of " + std::to_string(k) + " components");
  }
}

}  // namespace

void write_vtp(const std::filesystem::path& path, const PolyData& data, bool compress) {
  VtpWriteOptions o;
  o.encoding = compress ? VtpWriteOptions::Encoding::Base64Zlib : VtpWriteOptions::Encoding::Ascii;
  write_vtp(path, data, o);
}

void write_vtp(const std::filesystem::path& path, const PolyData& data, const VtpWriteOptions& options) {
  const std::string where = path.string();
  const auto npoints = static_cast<int64_t>(data.points.size());
  for (const auto* cells : {&data.lines, &data.polys}) {
    const char* field = cells == &data.lines ? "lines" : "polys";
    for (std::size_t i = 0; i < cells->size(); ++i)
      for (int64_t p : (*cells)[i])
        if (p < 0 || p >= npoints)
          fail(where, field, "cell " + std::to_string(i) + " refers to point " + std::to_string(p) + " of " +
                                 std::to_string(npoints));
  }
  check_arrays(where, "PointData", data.point_data, data.points.size());
  check_arrays(where, "CellData", data.cell_data, data.lines.size() + data.polys.size());
  check_arrays(where, "FieldData", data.field_data, std::nullopt);

  Writer w;
  w.where = where;
  w.options = options;
  std::string& x = w.xml;
  x = "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\"";
  // VTK marks files with 64-bit headers as version 1.0.
  x += options.header_uint64 ? " version=\"1.0\"" : " version=\"0.1\"";
  x += " byte_order=\"LittleEndian\"";
  x += options.header_uint64 ? " header_type=\"UInt64\"" : " header_type=\"UInt32\"";
  if (options.encoding == VtpWriteOptions::Encoding::Base64Zlib) x += " compressor=\"vtkZLibDataCompressor\"";
  x += ">\n  <PolyData>\n";
  if (!data.field_data.empty() || !data.field_strings.empty()) {
    x += "    <FieldData>\n";
    for (const auto& [name, a] : data.field_data)
      w.data_array(name, a, a.tuples(), "      ", "FieldData " + name);
    for (const auto& [name, s] : data.field_strings) w.string_array(name, s, "      ");
    x += "    </FieldData>\n";
  }
  x += "    <Piece NumberOfPoints=\"" + std::to_string(npoints) + "\" NumberOfVerts=\"0\" NumberOfLines=\"" +
       std::to_string(data.lines.size()) + "\" NumberOfStrips=\"0\" NumberOfPolys=\"" +
       std::to_string(data.polys.size()) + "\">\n";
  x += "      <PointData";
  if (!data.point_normals.empty() && data.point_data.count(data.point_normals) &&
      data.point_data.at(data.point_normals).components == 3)
    x += " Normals=\"" + xml_escape(data.point_normals) + "\"";
  x += ">\n";
  for (const auto& [name, a] : data.point_data) w.data_array(name, a, std::nullopt, "        ", "PointData " + name);
  x += "      </PointData>\n      <CellData>\n";
  for (const auto& [name, a] : data.cell_data) w.data_array(name, a, std::nullopt, "        ", "CellData " + name);
  x += "      </CellData>\n      <Points>\n";
  DataArray pts;
  pts.components = 3;
  pts.values.reserve(data.points.size() * 3);
  for (const auto& p : data.points) pts.values.insert(pts.values.end(), {p.x(), p.y(), p.z()});
  w.data_array("Points", pts, std::nullopt, "        ", "Points");
  x += "      </Points>\n";
  w.cells("Verts", {});
  w.cells("Lines", data.lines);
  w.cells("Strips", {});
  w.cells("Polys", data.polys);
  x += "    </Piece>\n  </PolyData>\n</VTKFile>\n";
  write_file_atomic(path, x);
}

}  // namespace endoproto::vtk
