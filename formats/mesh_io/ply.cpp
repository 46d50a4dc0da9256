// PLY (Stanford polygon file), ascii and binary of either byte order. Reads element "vertex"
// (x y z, optional nx ny nz) and element "face" (list "vertex_indices" or "vertex_index", optional
// "label"); every other element and property is skipped by its declared type.
#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_formats.hpp"

namespace endoproto::mesh_formats {

namespace {

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

std::optional<PlyType> parse_type(std::string_view s) {
  if (s == "char" || s == "int8") return PlyType::Int8;
  if (s == "uchar" || s == "uint8") return PlyType::UInt8;
  if (s == "short" || s == "int16") return PlyType::Int16;
  if (s == "ushort" || s == "uint16") return PlyType::UInt16;
  if (s == "int" || s == "int32") return PlyType::Int32;
  if (s == "uint" || s == "uint32") return PlyType::UInt32;
  if (s == "float" || s == "float32") return PlyType::Float32;
  if (s == "double" || s == "float64") return PlyType::Float64;
  return std::nullopt;
}

std::size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::Int8: case PlyType::UInt8: return 1;
    case PlyType::Int16: case PlyType::UInt16: return 2;
    case PlyType::Int32: case PlyType::UInt32: case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
  }
  return 1;
}

struct Property {
  std::string name;
  PlyType type = PlyType::Float32;  // item type for lists
  bool is_list = false;
  PlyType count_type = PlyType::UInt8;
};

struct Element {
  std::string name;
  std::int64_t count = 0;
  std::vector<Property> props;
};

enum class Encoding { Ascii, BinaryLE, BinaryBE };

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const std::size_t b = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
  return out;
}

// Sequential values of the body, ascii tokens or binary words.
class Body {
 public:
  Body(std::string_view data, Encoding enc, const std::string& where) : data_(data), enc_(enc), where_(where) {}

  std::size_t remaining() const { return data_.size() - pos_; }

  double value(PlyType t, const std::string& field) {
    if (enc_ == Encoding::Ascii) return ascii_value(field);
    const std::size_t n = type_size(t);
    if (remaining() < n) fail(where_, field, "file ends early");
    char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    const bool swap = (enc_ == Encoding::BinaryBE) != (std::endian::native == std::endian::big);
    if (swap) std::reverse(b, b + n);
    switch (t) {
      case PlyType::Int8: return static_cast<std::int8_t>(b[0]);
      case PlyType::UInt8: return static_cast<std::uint8_t>(b[0]);
      case PlyType::Int16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
      case PlyType::UInt16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
      case PlyType::Int32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
      case PlyType::UInt32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
      case PlyType::Float32: { float v; std::memcpy(&v, b, 4); return v; }
      case PlyType::Float64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }

  std::int64_t integer(PlyType t, const std::string& field) {
    const double v = value(t, field);
    if (!(std::abs(v) < 9.0e15) || v != std::floor(v)) fail(where_, field, "value " + std::to_string(v) + " is not an integer");
    return static_cast<std::int64_t>(v);
  }

  // Lower bound of the bytes one item of type t takes, for checking counts before allocating
  // (ascii: a digit and a separator; the file's last item may lack the separator, hence the +1
  // where callers divide the remaining bytes).
  std::size_t min_size(PlyType t) const { return enc_ == Encoding::Ascii ? 2 : type_size(t); }

 private:
  double ascii_value(const std::string& field) {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    const std::size_t b = pos_;
    while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    if (pos_ == b) fail(where_, field, "file ends early");
    double v = 0;
    const auto [p, ec] = std::from_chars(data_.data() + b, data_.data() + pos_, v);
    if (ec != std::errc{} || p != data_.data() + pos_)
      fail(where_, field, "\"" + std::string(data_.substr(b, std::min<std::size_t>(pos_ - b, 40))) + "\" is not a number");
    return v;
  }

  std::string_view data_;
  Encoding enc_;
  const std::string& where_;
  std::size_t pos_ = 0;
};

void skip_property(Body& body, const Property& p, const std::string& where, const std::string& field) {
  if (!p.is_list) {
    body.value(p.type, field);
    return;
  }
  const std::int64_t n = body.integer(p.count_type, field);
  if (n < 0 || static_cast<std::uint64_t>(n) > (body.remaining() + 1) / body.min_size(p.type))
    fail(where, field, "list of " + std::to_string(n) + " " + p.name + " items exceeds the rest of the file");
  for (std::int64_t i = 0; i < n; ++i) body.value(p.type, field);
}

}  // namespace

TaggedMesh read_ply(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const std::string bytes = read_file_bytes(path, limits.max_bytes);
  TaggedMesh t;

  // Header: text lines up to "end_header".
  std::vector<Element> elements;
  std::optional<Encoding> encoding;
  std::size_t pos = 0, line_no = 0;
  bool ended = false;
  while (pos < bytes.size() && !ended) {
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    std::string_view line(bytes.data() + pos, eol - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = std::min(eol + 1, bytes.size());
    ++line_no;
    const std::string at = "line " + std::to_string(line_no) + ": ";
    if (line_no == 1) {
      if (line != "ply") fail(where, "header", "does not start with \"ply\"");
      continue;
    }
    const auto w = split(line);
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") {
      if (!t.tag) t.tag = find_space_tag(line);
    } else if (w[0] == "format") {
      if (w.size() < 2) fail(where, "header", at + "format without a name");
      if (w[1] == "ascii") encoding = Encoding::Ascii;
      else if (w[1] == "binary_little_endian") encoding = Encoding::BinaryLE;
      else if (w[1] == "binary_big_endian") encoding = Encoding::BinaryBE;
      else fail(where, "header", at + "unknown format \"" + std::string(w[1]) + "\"");
    } else if (w[0] == "element") {
      if (w.size() != 3) fail(where, "header", at + "expected \"element NAME COUNT\"");
      Element e;
      e.name = std::string(w[1]);
      const auto [p, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (ec != std::errc{} || p != w[2].data() + w[2].size() || e.count < 0)
        fail(where, "element " + e.name, at + "count \"" + std::string(w[2]) + "\" is not a non-negative integer");
      if (e.count > limits.max_elements)
        fail(where, "element " + e.name, at + "count " + std::to_string(e.count) + " exceeds the limit of " +
                                             std::to_string(limits.max_elements));
      elements.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (elements.empty()) fail(where, "header", at + "property before any element");
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        const auto ct = parse_type(w[2]), it = parse_type(w[3]);
        if (!ct || !it) fail(where, "header", at + "unknown list types \"" + std::string(w[2]) + " " + std::string(w[3]) + "\"");
        if (*ct == PlyType::Float32 || *ct == PlyType::Float64) fail(where, "header", at + "list count of a floating type");
        p.is_list = true;
        p.count_type = *ct;
        p.type = *it;
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        const auto ty = parse_type(w[1]);
        if (!ty) fail(where, "header", at + "unknown property type \"" + std::string(w[1]) + "\"");
        p.type = *ty;
        p.name = std::string(w[2]);
      } else {
        fail(where, "header", at + "expected \"property TYPE NAME\" or \"property list COUNT_TYPE TYPE NAME\"");
      }
      elements.back().props.push_back(std::move(p));
    } else if (w[0] == "end_header") {
      ended = true;
    } else {
      fail(where, "header", at + "unexpected \"" + std::string(w[0].substr(0, 40)) + "\"");
    }
  }
  if (!ended) fail(where, "header", "no end_header line");
  if (!encoding) fail(where, "header", "no format line");

  std::int64_t nverts = 0;
  for (const Element& e : elements)
    if (e.name == "vertex") nverts = e.count;

  Body body(std::string_view(bytes).substr(pos), *encoding, where);
  bool have_labels = false;
  for (const Element& e : elements) {
    const std::string field = "element " + e.name;
    std::size_t min_record = 0;
    for (const Property& p : e.props) min_record += p.is_list ? body.min_size(p.count_type) : body.min_size(p.type);
    if (min_record > 0 && static_cast<std::uint64_t>(e.count) > (body.remaining() + 1) / min_record)
      fail(where, field, std::to_string(e.count) + " records need at least " + std::to_string(e.count * min_record) +
                             " bytes, only " + std::to_string(body.remaining()) + " remain");
    auto find = [&](std::string_view name) -> int {
      for (std::size_t i = 0; i < e.props.size(); ++i)
        if (e.props[i].name == name) return static_cast<int>(i);
      return -1;
    };
    if (e.name == "vertex") {
      int xyz[3] = {find("x"), find("y"), find("z")};
      int nxyz[3] = {find("nx"), find("ny"), find("nz")};
      for (int c = 0; c < 3; ++c)
        if (xyz[c] < 0 || e.props[xyz[c]].is_list) fail(where, field, std::string("no scalar property ") + "xyz"[c]);
      const bool normals = nxyz[0] >= 0 && nxyz[1] >= 0 && nxyz[2] >= 0 && !e.props[nxyz[0]].is_list &&
                           !e.props[nxyz[1]].is_list && !e.props[nxyz[2]].is_list;
      t.mesh.vertices.resize(static_cast<std::size_t>(e.count));
      if (normals) t.mesh.vertex_normals.resize(static_cast<std::size_t>(e.count));
      for (std::int64_t v = 0; v < e.count; ++v) {
        const std::string vfield = "vertex " + std::to_string(v);
        for (int pi = 0; pi < static_cast<int>(e.props.size()); ++pi) {
          const Property& p = e.props[pi];
          if (p.is_list) {
            skip_property(body, p, where, vfield);
            continue;
          }
          const double value = body.value(p.type, vfield);
          for (int c = 0; c < 3; ++c) {
            if (pi == xyz[c]) t.mesh.vertices[v][c] = value;
            if (normals && pi == nxyz[c]) t.mesh.vertex_normals[v][c] = value;
          }
        }
      }
    } else if (e.name == "face") {
      int list = find("vertex_indices");
      if (list < 0) list = find("vertex_index");
      if (e.count > 0 && (list < 0 || !e.props[list].is_list))
        fail(where, field, "no list property vertex_indices or vertex_index");
      const int label = find("label");
      have_labels = label >= 0 && !e.props[label].is_list;
      t.mesh.faces.reserve(static_cast<std::size_t>(e.count));
      std::vector<std::int32_t> poly;
      for (std::int64_t f = 0; f < e.count; ++f) {
        const std::string ffield = "face " + std::to_string(f);
        std::int32_t face_label = 0;
        for (int pi = 0; pi < static_cast<int>(e.props.size()); ++pi) {
          const Property& p = e.props[pi];
          if (pi == list) {
            const std::int64_t n = body.integer(p.count_type, ffield);
            if (n < 3) fail(where, ffield, "polygon of " + std::to_string(n) + " vertices");
            if (static_cast<std::uint64_t>(n) > (body.remaining() + 1) / body.min_size(p.type))
              fail(where, ffield, std::to_string(n) + " vertex indices exceed the rest of the file");
            poly.clear();
            for (std::int64_t k = 0; k < n; ++k) {
              const std::int64_t i = body.integer(p.type, ffield);
              if (i < 0 || i >= nverts)
                fail(where, ffield, "vertex index " + std::to_string(i) + " out of range (" + std::to_string(nverts) +
                                        " vertices)");
              poly.push_back(static_cast<std::int32_t>(i));
            }
            for (std::size_t k = 1; k + 1 < poly.size(); ++k) t.mesh.faces.push_back({poly[0], poly[k], poly[k + 1]});
            if (static_cast<std::int64_t>(t.mesh.faces.size()) > limits.max_elements)
              fail(where, ffield, "more triangles than the limit of " + std::to_string(limits.max_elements));
          } else if (have_labels && pi == label) {
            const std::int64_t v = body.integer(p.type, ffield + " label");
            if (v < std::numeric_limits<std::int32_t>::min() || v > std::numeric_limits<std::int32_t>::max())
              fail(where, ffield + " label", std::to_string(v) + " out of the Int32 range");
            face_label = static_cast<std::int32_t>(v);
          } else {
            skip_property(body, p, where, ffield);
          }
        }
        if (have_labels) t.mesh.face_labels.resize(t.mesh.faces.size(), face_label);
      }
    } else {
      for (std::int64_t i = 0; i < e.count; ++i)
        for (const Property& p : e.props) skip_property(body, p, where, field);
    }
  }
  return t;
}

namespace {

template <class T>
void append_le(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

}  // namespace

void write_ply(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame, bool binary) {
  const bool normals = !mesh.vertex_normals.empty();
  const bool labels = !mesh.face_labels.empty();
  std::string out = "ply\n";
  out += binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += std::string("comment SPACE=") + frame_name(frame) + "\ncomment written by endoproto\n";
  out += "element vertex " + std::to_string(mesh.vertices.size()) + "\n";
  out += "property double x\nproperty double y\nproperty double z\n";
  if (normals) out += "property double nx\nproperty double ny\nproperty double nz\n";
  out += "element face " + std::to_string(mesh.faces.size()) + "\n";
  out += "property list uchar int vertex_indices\n";
  if (labels) out += "property int label\n";
  out += "end_header\n";
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    for (int c = 0; c < (normals ? 6 : 3); ++c) {
      const double x = c < 3 ? mesh.vertices[v][c] : mesh.vertex_normals[v][c - 3];
      if (binary) {
        append_le<double>(out, x);
      } else {
        if (c) out += ' ';
        append_number(out, x);
      }
    }
    if (!binary) out += '\n';
  }
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    if (binary) {
      out += static_cast<char>(3);
      for (int c = 0; c < 3; ++c) append_le<std::int32_t>(out, mesh.faces[f][c]);
      if (labels) append_le<std::int32_t>(out, mesh.face_labels[f]);
    } else {
      out += '3';
      for (int c = 0; c < 3; ++c) {
        out += ' ';
        out += std::to_string(mesh.faces[f][c]);
      }
      if (labels) {
        out += ' ';
        out += std::to_string(mesh.face_labels[f]);
      }
      out += '\n';
    }
  }
  write_file_atomic(path, out);
}

}  // namespace endoproto::mesh_formats
