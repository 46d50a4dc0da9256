// Wavefront OBJ, geometry only: "v", "vn" and "f" statements (v, v/vt, v//vn, v/vt/vn corners,
// negative indices counting back from the latest vertex, polygons fan-triangulated). Texture
// coordinates, groups, materials, lines and points are ignored. Normals are kept only when they
// map one to one onto vertices (every corner of a vertex names the same normal).
#include <array>
#include <cctype>
#include <cstdint>
#include <limits>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_formats.hpp"

namespace endoproto::mesh_formats {

namespace {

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

struct Corner {
  std::int64_t v = -1;   // 0-based, resolved
  std::int64_t vn = -1;  // 0-based, resolved; -1 when the corner names no normal
};

}  // namespace

TaggedMesh read_obj(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const std::string bytes = read_file_bytes(path, limits.max_bytes);
  TaggedMesh t;
  std::vector<Eigen::Vector3d> normals;
  std::vector<std::array<Corner, 3>> corners;  // per triangle
  std::vector<std::size_t> face_line;          // source line of each triangle, for errors
  std::vector<Corner> poly;
  std::size_t pos = 0, line_no = 0;
  std::string joined;
  while (pos < bytes.size()) {
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    std::string_view line(bytes.data() + pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::size_t first_line = line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    // A trailing backslash continues the statement on the next line.
    if (!line.empty() && line.back() == '\\') {
      joined.assign(line.substr(0, line.size() - 1));
      while (pos < bytes.size()) {
        std::size_t e2 = bytes.find('\n', pos);
        if (e2 == std::string::npos) e2 = bytes.size();
        std::string_view next(bytes.data() + pos, e2 - pos);
        pos = e2 + 1;
        ++line_no;
        if (!next.empty() && next.back() == '\r') next.remove_suffix(1);
        const bool more = !next.empty() && next.back() == '\\';
        joined += ' ';
        joined += more ? next.substr(0, next.size() - 1) : next;
        if (!more) break;
      }
      line = joined;
    }
    const std::size_t hash = line.find('#');
    if (hash != std::string_view::npos) {
      if (!t.tag) t.tag = find_space_tag(line.substr(hash));
      line = line.substr(0, hash);
    }
    const auto w = split(line);
    if (w.empty()) continue;
    const std::string at = "line " + std::to_string(first_line) + ": ";
    auto number = [&](std::string_view tok, const char* field) {
      double v = 0;
      const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
      if (ec != std::errc{} || p != tok.data() + tok.size())
        fail(where, field, at + "\"" + std::string(tok.substr(0, 40)) + "\" is not a number");
      return v;
    };
    if (w[0] == "v" || w[0] == "vn") {
      const bool is_v = w[0] == "v";
      const char* field = is_v ? "v" : "vn";
      if (w.size() < 4) fail(where, field, at + "fewer than 3 coordinates");
      const Eigen::Vector3d p(number(w[1], field), number(w[2], field), number(w[3], field));
      auto& list = is_v ? t.mesh.vertices : normals;
      if (static_cast<std::int64_t>(list.size()) >= limits.max_elements)
        fail(where, field, at + "more than the limit of " + std::to_string(limits.max_elements));
      list.push_back(p);
    } else if (w[0] == "f") {
      const std::string field = "face " + std::to_string(corners.size());
      if (w.size() < 4) fail(where, field, at + "fewer than 3 corners");
      poly.clear();
      for (std::size_t k = 1; k < w.size(); ++k) {
        const std::string_view tok = w[k];
        // Up to three '/'-separated integers; the middle (texture) one is ignored.
        std::string_view parts[3];
        std::size_t np = 0, b = 0;
        for (std::size_t i = 0; i <= tok.size(); ++i) {
          if (i == tok.size() || tok[i] == '/') {
            if (np == 3) fail(where, field, at + "corner \"" + std::string(tok) + "\" has more than 3 parts");
            parts[np++] = tok.substr(b, i - b);
            b = i + 1;
          }
        }
        auto resolve = [&](std::string_view s, std::size_t count, const char* what) -> std::int64_t {
          std::int64_t i = 0;
          const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), i);
          if (s.empty() || ec != std::errc{} || p != s.data() + s.size())
            fail(where, field, at + what + " index \"" + std::string(s.substr(0, 40)) + "\" is not an integer");
          if (i == 0) fail(where, field, at + what + " index 0 (OBJ indices start at 1)");
          // Negative: relative to the elements defined so far; positive ones are checked once
          // the whole file is read (they may refer forward).
          if (i < 0) {
            if (-i > static_cast<std::int64_t>(count))
              fail(where, field, at + what + " index " + std::to_string(i) + " reaches before the first of " +
                                     std::to_string(count));
            return static_cast<std::int64_t>(count) + i;
          }
          return i - 1;
        };
        Corner c;
        c.v = resolve(parts[0], t.mesh.vertices.size(), "vertex");
        if (np == 3 && !parts[2].empty()) c.vn = resolve(parts[2], normals.size(), "normal");
        poly.push_back(c);
      }
      for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
        corners.push_back({poly[0], poly[k], poly[k + 1]});
        face_line.push_back(first_line);
      }
      if (static_cast<std::int64_t>(corners.size()) > limits.max_elements)
        fail(where, field, at + "more triangles than the limit of " + std::to_string(limits.max_elements));
    }
  }
  const auto nv = static_cast<std::int64_t>(t.mesh.vertices.size());
  const auto nn = static_cast<std::int64_t>(normals.size());
  if (nv > std::numeric_limits<std::int32_t>::max()) fail(where, "v", "too many vertices for 32-bit indices");
  std::vector<std::int64_t> normal_of(static_cast<std::size_t>(nv), -1);
  bool normals_usable = nn > 0;
  t.mesh.faces.reserve(corners.size());
  for (std::size_t f = 0; f < corners.size(); ++f) {
    std::array<std::int32_t, 3> face;
    for (int k = 0; k < 3; ++k) {
      const Corner& c = corners[f][k];
      const std::string field = "face " + std::to_string(f);
      const std::string at = "line " + std::to_string(face_line[f]) + ": ";
      if (c.v >= nv)
        fail(where, field, at + "vertex index " + std::to_string(c.v + 1) + " out of range (" + std::to_string(nv) +
                               " vertices)");
      if (c.vn >= nn)
        fail(where, field, at + "normal index " + std::to_string(c.vn + 1) + " out of range (" + std::to_string(nn) +
                               " normals)");
      face[k] = static_cast<std::int32_t>(c.v);
      auto& slot = normal_of[static_cast<std::size_t>(c.v)];
      if (c.vn < 0 || (slot >= 0 && slot != c.vn)) normals_usable = false;
      slot = c.vn;
    }
    t.mesh.faces.push_back(face);
  }
  for (std::int64_t s : normal_of)
    if (s < 0) normals_usable = false;
  if (normals_usable) {
    t.mesh.vertex_normals.resize(static_cast<std::size_t>(nv));
    for (std::size_t v = 0; v < normal_of.size(); ++v) t.mesh.vertex_normals[v] = normals[static_cast<std::size_t>(normal_of[v])];
  }
  return t;
}

void write_obj(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame) {
  const bool normals = !mesh.vertex_normals.empty();
  std::string out = "# written by endoproto\n# SPACE=";
  out += frame_name(frame);
  out += "\n";
  for (const auto& v : mesh.vertices) {
    out += "v ";
    for (int c = 0; c < 3; ++c) {
      append_number(out, v[c]);
      out += c < 2 ? ' ' : '\n';
    }
  }
  for (const auto& n : mesh.vertex_normals) {
    out += "vn ";
    for (int c = 0; c < 3; ++c) {
      append_number(out, n[c]);
      out += c < 2 ? ' ' : '\n';
    }
  }
  for (const auto& f : mesh.faces) {
    out += 'f';
    for (int c = 0; c < 3; ++c) {
      const std::string i = std::to_string(f[c] + 1);
      out += ' ';
      out += i;
      if (normals) out += "//" + i;
    }
    out += '\n';
  }
  write_file_atomic(path, out);
}

}  // namespace endoproto::mesh_formats
