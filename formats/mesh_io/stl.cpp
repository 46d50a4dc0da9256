// STL, binary and ascii. STL stores each triangle with its own three corners; the reader welds
// corners at exactly equal positions into shared vertices so the mesh comes out indexed.
#include <array>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <unordered_map>

#include <Eigen/Geometry>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_formats.hpp"

namespace endoproto::mesh_formats {

namespace {

constexpr std::size_t kHeader = 84;  // 80 bytes of text, then the UInt32 triangle count
constexpr std::size_t kRecord = 50;  // normal, 3 corners (12 float32), UInt16 attribute

struct Welder {
  struct KeyHash {
    std::size_t operator()(const std::array<std::uint64_t, 3>& k) const {
      std::uint64_t h = 1469598103934665603ull;
      for (std::uint64_t v : k) h = (h ^ v) * 1099511628211ull ^ (v >> 29);
      return static_cast<std::size_t>(h);
    }
  };
  std::unordered_map<std::array<std::uint64_t, 3>, std::int32_t, KeyHash> index;
  SurfaceMesh* mesh;

  std::int32_t add(const Eigen::Vector3d& p) {
    std::array<std::uint64_t, 3> key;
    // -0.0 and +0.0 are the same position.
    for (int c = 0; c < 3; ++c) key[c] = std::bit_cast<std::uint64_t>(p[c] == 0.0 ? 0.0 : p[c]);
    const auto [it, inserted] = index.try_emplace(key, static_cast<std::int32_t>(mesh->vertices.size()));
    if (inserted) mesh->vertices.push_back(p);
    return it->second;
  }
};

float load_f32_le(const char* p) {
  std::uint32_t u = 0;
  for (int i = 3; i >= 0; --i) u = (u << 8) | static_cast<unsigned char>(p[i]);
  return std::bit_cast<float>(u);
}

bool is_ascii_stl(std::string_view bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
  if (bytes.compare(i, 5, "solid") != 0) return false;
  // Many binary STL headers start with "solid" too: a binary file's size matches its count.
  if (bytes.size() >= kHeader) {
    std::uint32_t count = 0;
    for (int k = 3; k >= 0; --k) count = (count << 8) | static_cast<unsigned char>(bytes[80 + k]);
    if (kHeader + std::uint64_t{count} * kRecord == bytes.size()) return false;
  }
  // Text has no control bytes other than white space, and says "facet" or "endsolid" early.
  const std::string_view head = bytes.substr(0, 4096);
  for (unsigned char ch : head)
    if (ch < 0x20 && ch != '\n' && ch != '\r' && ch != '\t' && ch != '\f' && ch != '\v') return false;
  return head.find("facet") != std::string_view::npos || head.find("endsolid") != std::string_view::npos;
}

TaggedMesh read_binary(std::string_view bytes, const std::string& where, const ReadLimits& limits) {
  if (bytes.size() < kHeader)
    fail(where, "header", "file of " + std::to_string(bytes.size()) + " bytes is shorter than the 84-byte binary STL header");
  std::uint32_t count = 0;
  for (int k = 3; k >= 0; --k) count = (count << 8) | static_cast<unsigned char>(bytes[80 + k]);
  const std::uint64_t need = kHeader + std::uint64_t{count} * kRecord;
  if (need > bytes.size())
    fail(where, "triangle count",
         std::to_string(count) + " triangles need " + std::to_string(need) + " bytes, file has " +
             std::to_string(bytes.size()));
  if (count > limits.max_elements || std::uint64_t{count} * 3 > std::numeric_limits<std::int32_t>::max())
    fail(where, "triangle count", std::to_string(count) + " triangles exceed the limit of " +
                                      std::to_string(limits.max_elements));
  TaggedMesh t;
  // The header is free text; stop at the first NUL like the C strings most writers put there.
  std::string_view header = bytes.substr(0, 80);
  header = header.substr(0, header.find('\0'));
  t.tag = find_space_tag(header);
  t.mesh.faces.reserve(count);
  Welder w{{}, &t.mesh};
  w.index.reserve(count);
  const char* r = bytes.data() + kHeader;
  for (std::uint32_t f = 0; f < count; ++f, r += kRecord) {
    std::array<std::int32_t, 3> face;
    for (int c = 0; c < 3; ++c) {
      const char* p = r + 12 + 12 * c;
      face[c] = w.add({load_f32_le(p), load_f32_le(p + 4), load_f32_le(p + 8)});
    }
    t.mesh.faces.push_back(face);
  }
  return t;
}

class AsciiCursor {
 public:
  AsciiCursor(std::string_view text, const std::string& where) : text_(text), where_(where) {}

  // Next white-space separated token; empty at the end.
  std::string_view next() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
    const std::size_t b = pos_;
    while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
    return text_.substr(b, pos_ - b);
  }

  std::string_view rest_of_line() {
    const std::size_t b = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    return text_.substr(b, pos_ - b);
  }

  double number(const std::string& field) {
    const std::string_view tok = next();
    double v = 0;
    const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (tok.empty() || ec != std::errc{} || p != tok.data() + tok.size())
      error(field, std::string("\"") + std::string(tok.substr(0, 40)) + "\" is not a number");
    return v;
  }

  void expect(std::string_view word, const std::string& field) {
    const std::string_view tok = next();
    if (tok != word) error(field, "expected \"" + std::string(word) + "\", found \"" + std::string(tok.substr(0, 40)) + "\"");
  }

  [[noreturn]] void error(const std::string& field, const std::string& what) const {
    fail(where_, field, "line " + std::to_string(line_) + ": " + what);
  }

  std::size_t remaining() const { return text_.size() - pos_; }

 private:
  std::string_view text_;
  const std::string& where_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

TaggedMesh read_ascii(std::string_view text, const std::string& where, const ReadLimits& limits) {
  TaggedMesh t;
  Welder w{{}, &t.mesh};
  AsciiCursor cur(text, where);
  cur.expect("solid", "solid");
  t.tag = find_space_tag(cur.rest_of_line());
  std::vector<std::int32_t> loop;
  std::int64_t facet = 0;
  while (true) {
    const std::string_view tok = cur.next();
    if (tok.empty()) break;  // files cut after the last endfacet are common; accept them
    if (tok == "endsolid") {
      cur.rest_of_line();
      const std::string_view again = cur.next();
      if (again.empty()) break;
      if (again != "solid") cur.error("solid", "expected \"solid\" or the end, found \"" + std::string(again.substr(0, 40)) + "\"");
      cur.rest_of_line();
      continue;
    }
    const std::string field = "facet " + std::to_string(facet);
    if (tok != "facet") cur.error(field, "expected \"facet\" or \"endsolid\", found \"" + std::string(tok.substr(0, 40)) + "\"");
    cur.expect("normal", field);
    for (int c = 0; c < 3; ++c) cur.number(field + " normal");
    cur.expect("outer", field);
    cur.expect("loop", field);
    loop.clear();
    while (true) {
      const std::string_view v = cur.next();
      if (v == "endloop") break;
      if (v != "vertex") cur.error(field, "expected \"vertex\" or \"endloop\", found \"" + std::string(v.substr(0, 40)) + "\"");
      Eigen::Vector3d p;
      for (int c = 0; c < 3; ++c) p[c] = cur.number(field + " vertex");
      loop.push_back(w.add(p));
    }
    cur.expect("endfacet", field);
    if (loop.size() < 3) cur.error(field, "loop of " + std::to_string(loop.size()) + " vertices");
    for (std::size_t k = 1; k + 1 < loop.size(); ++k) t.mesh.faces.push_back({loop[0], loop[k], loop[k + 1]});
    if (static_cast<std::int64_t>(t.mesh.faces.size()) > limits.max_elements)
      cur.error(field, "more triangles than the limit of " + std::to_string(limits.max_elements));
    ++facet;
  }
  return t;
}

Eigen::Vector3d face_normal(const SurfaceMesh& m, const std::array<std::int32_t, 3>& f) {
  const Eigen::Vector3d n = (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

void append_f32_le(std::string& out, float v) {
  const auto u = std::bit_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) out += static_cast<char>((u >> (8 * i)) & 0xFF);
}

}  // namespace

TaggedMesh read_stl(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const std::string bytes = read_file_bytes(path, limits.max_bytes);
  return is_ascii_stl(bytes) ? read_ascii(bytes, where, limits) : read_binary(bytes, where, limits);
}

void write_stl(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame, bool binary) {
  const std::string where = path.string();
  const std::string tag = std::string("endoproto SPACE=") + frame_name(frame);
  std::string out;
  if (binary) {
    if (mesh.faces.size() > std::numeric_limits<std::uint32_t>::max())
      fail(where, "triangle count", std::to_string(mesh.faces.size()) + " triangles do not fit binary STL");
    // Not starting with "solid", so no reader takes it for ascii.
    out = tag;
    out.resize(80, ' ');
    const auto count = static_cast<std::uint32_t>(mesh.faces.size());
    for (int i = 0; i < 4; ++i) out += static_cast<char>((count >> (8 * i)) & 0xFF);
    out.reserve(kHeader + mesh.faces.size() * kRecord);
    for (const auto& f : mesh.faces) {
      const Eigen::Vector3d n = face_normal(mesh, f);
      for (int c = 0; c < 3; ++c) append_f32_le(out, static_cast<float>(n[c]));
      for (int k = 0; k < 3; ++k)
        for (int c = 0; c < 3; ++c) append_f32_le(out, static_cast<float>(mesh.vertices[f[k]][c]));
      out += '\0';
      out += '\0';
    }
  } else {
    out = "solid " + tag + "\n";
    for (const auto& f : mesh.faces) {
      const Eigen::Vector3d n = face_normal(mesh, f);
      out += "facet normal ";
      for (int c = 0; c < 3; ++c) {
        append_number(out, n[c]);
        out += c < 2 ? ' ' : '\n';
      }
      out += " outer loop\n";
      for (int k = 0; k < 3; ++k) {
        out += "  vertex ";
        for (int c = 0; c < 3; ++c) {
          append_number(out, mesh.vertices[f[k]][c]);
          out += c < 2 ? ' ' : '\n';
        }
      }
      out += " endloop\nendfacet\n";
    }
    out += "endsolid " + tag + "\n";
  }
  write_file_atomic(path, out);
}

}  // namespace endoproto::mesh_formats
