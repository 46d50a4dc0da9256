// SurfaceMesh as a legacy VTK file (.vtk, DATASET POLYDATA), ascii or binary (big endian), file
// versions 1.0 to 5.1: POINTS, VERTICES and LINES (validated, dropped), POLYGONS (fan-
// triangulated), TRIANGLE_STRIPS (split keeping the strip's orientation); POINT_DATA NORMALS
// and the CELL_DATA arrays "FaceLabel" (face labels) and "ModelFaceID" / "CellEntityIds" (face
// groups), as SCALARS or FIELD arrays. Other attributes are read over and dropped. The frame
// tag is the title line's "SPACE=RAS" / "SPACE=LPS".
//
// Cells are numbered as vtkPolyData numbers them (verts, lines, polys, strips), whatever the
// order of the sections in the file.
#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/mesh_io/mesh_formats.hpp"

namespace endoproto::mesh_formats {

namespace {

std::string upper(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

// Bytes per value of a legacy type name in a binary file; 0 for an unknown (or "bit") type.
int type_size(std::string_view type) {
  const std::string t = upper(type);
  if (t == "UNSIGNED_CHAR" || t == "CHAR" || t == "SIGNED_CHAR" || t == "VTKTYPEINT8" || t == "VTKTYPEUINT8") return 1;
  if (t == "UNSIGNED_SHORT" || t == "SHORT" || t == "VTKTYPEINT16" || t == "VTKTYPEUINT16") return 2;
  if (t == "UNSIGNED_INT" || t == "INT" || t == "FLOAT" || t == "VTKIDTYPE" || t == "VTKTYPEINT32" ||
      t == "VTKTYPEUINT32" || t == "VTKTYPEFLOAT32")
    return 4;
  if (t == "UNSIGNED_LONG" || t == "LONG" || t == "DOUBLE" || t == "VTKTYPEINT64" || t == "VTKTYPEUINT64" ||
      t == "VTKTYPEFLOAT64")
    return 8;
  return 0;
}

enum class Kind { Real, Signed, Unsigned };

Kind kind_of(std::string_view type) {
  const std::string t = upper(type);
  if (t == "FLOAT" || t == "DOUBLE" || t.rfind("VTKTYPEFLOAT", 0) == 0) return Kind::Real;
  if (t.rfind("UNSIGNED", 0) == 0 || t.rfind("VTKTYPEUINT", 0) == 0) return Kind::Unsigned;
  return Kind::Signed;
}

double decode_big_endian(const unsigned char* p, int size, Kind kind) {
  std::uint64_t u = 0;
  for (int i = 0; i < size; ++i) u = (u << 8) | p[i];
  if (kind == Kind::Real)
    return size == 4 ? double{std::bit_cast<float>(static_cast<std::uint32_t>(u))} : std::bit_cast<double>(u);
  if (kind == Kind::Unsigned) return static_cast<double>(u);
  const int shift = 64 - 8 * size;  // sign-extend
  return static_cast<double>(static_cast<std::int64_t>(u << shift) >> shift);
}

class LegacyCursor {
 public:
  LegacyCursor(std::string_view bytes, const std::string& where) : b_(bytes), where_(&where) {}

  // The next non-blank line, without its end; empty at the end of the file.
  std::string_view line() {
    while (pos_ < b_.size() && std::isspace(static_cast<unsigned char>(b_[pos_]))) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < b_.size() && b_[pos_] != '\n') ++pos_;
    std::string_view l = b_.substr(start, pos_ - start);
    if (pos_ < b_.size()) ++pos_;  // the newline: binary data starts right after it
    while (!l.empty() && std::isspace(static_cast<unsigned char>(l.back()))) l.remove_suffix(1);
    return l;
  }
  // The very next line, blank or not (the header's title).
  std::string_view raw_line() {
    const std::size_t start = pos_;
    while (pos_ < b_.size() && b_[pos_] != '\n') ++pos_;
    std::string_view l = b_.substr(start, pos_ - start);
    if (pos_ < b_.size()) ++pos_;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    return l;
  }

  // `count` values of `type`, validated against what the file can still hold before allocating.
  std::vector<double> values(std::int64_t count, const std::string& type, bool binary, const std::string& field) {
    const int size = type_size(type);
    if (size == 0) fail(*where_, field, "unsupported data type \"" + type.substr(0, 40) + "\"");
    const std::int64_t left = static_cast<std::int64_t>(b_.size() - pos_);
    // An ascii value takes at least two bytes (a digit and a separator), but the last.
    const std::int64_t fits = binary ? left / size : (left + 1) / 2;
    if (count < 0 || count > fits)
      fail(*where_, field, std::to_string(count) + " values of " + type + " do not fit in the " + std::to_string(left) +
                              " bytes left in the file");
    std::vector<double> out(static_cast<std::size_t>(count));
    const Kind kind = kind_of(type);
    if (binary) {
      const auto* p = reinterpret_cast<const unsigned char*>(b_.data() + pos_);
      for (std::int64_t i = 0; i < count; ++i) out[static_cast<std::size_t>(i)] = decode_big_endian(p + i * size, size, kind);
      pos_ += static_cast<std::size_t>(count * size);
      return out;
    }
    const bool integer = kind != Kind::Real;
    for (std::int64_t i = 0; i < count; ++i) {
      while (pos_ < b_.size() && std::isspace(static_cast<unsigned char>(b_[pos_]))) ++pos_;
      const std::size_t start = pos_;
      while (pos_ < b_.size() && !std::isspace(static_cast<unsigned char>(b_[pos_]))) ++pos_;
      const std::string_view tok = b_.substr(start, pos_ - start);
      double v = 0.0;
      const auto [end, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
      const bool nan_text = !integer && (tok == "nan" || tok == "-nan" || tok == "NaN");
      if (tok.empty() || (!nan_text && (ec != std::errc{} || end != tok.data() + tok.size())) ||
          (integer && v != std::floor(v)))
        fail(*where_, field,
             "value " + std::to_string(i) + " of " + std::to_string(count) + ": \"" + std::string(tok.substr(0, 40)) +
                 "\" is not " + (integer ? "an integer" : "a number"));
      out[static_cast<std::size_t>(i)] = nan_text ? std::numeric_limits<double>::quiet_NaN() : v;
    }
    return out;
  }

  // Only white space is left (nothing is consumed).
  bool at_end() const {
    std::size_t p = pos_;
    while (p < b_.size() && std::isspace(static_cast<unsigned char>(b_[p]))) ++p;
    return p >= b_.size();
  }

 private:
  std::string_view b_;
  const std::string* where_;  // a pointer, so that a cursor can be saved and restored
  std::size_t pos_ = 0;
};

std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const std::size_t s = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > s) out.emplace_back(line.substr(s, i - s));
  }
  return out;
}

std::int64_t count_of(const std::string& text, const std::string& where, const std::string& field, std::int64_t max) {
  std::int64_t v = -1;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc{} || end != text.data() + text.size() || v < 0)
    fail(where, field, "\"" + text.substr(0, 40) + "\" is not a count");
  if (v > max) fail(where, field, std::to_string(v) + " exceeds the limit of " + std::to_string(max));
  return v;
}

// One section of cells as offsets into a connectivity list.
struct Cells {
  std::vector<std::int64_t> offsets{0};
  std::vector<std::int64_t> connectivity;
  std::size_t count() const { return offsets.size() - 1; }
};

struct LegacyParser {
  LegacyParser(std::string_view bytes, const std::string& w, const ReadLimits& l) : cur(bytes, w), where(w), limits(l) {}
  LegacyCursor cur;
  const std::string& where;
  const ReadLimits& limits;
  int major = 0;
  bool binary = false;
  std::int64_t npoints = -1;
  std::vector<double> points, normals;
  Cells verts, lines, polys, strips;
  std::vector<double> face_label_values, face_group_values;  // one per cell when present
  std::int64_t ncells_declared = -1;

  std::vector<std::string> expect_line(std::size_t min_tokens, const std::string& field) {
    const auto t = split(cur.line());
    if (t.size() < min_tokens) fail(where, field, "line has " + std::to_string(t.size()) + " words, expected " + std::to_string(min_tokens));
    return t;
  }

  Cells read_cells(const std::vector<std::string>& t) {
    const std::string field = t[0];
    if (t.size() < 3) fail(where, field, "expected \"" + field + " n size\"");
    const std::int64_t n = count_of(t[1], where, field + " count", limits.max_elements);
    const std::int64_t size = count_of(t[2], where, field + " size", limits.max_elements * 4);
    Cells c;
    if (major >= 5) {
      // n is the offsets' count (cells + 1), size the connectivity's.
      const auto o = expect_line(2, field + " OFFSETS");
      if (upper(o[0]) != "OFFSETS") fail(where, field, "expected OFFSETS, found \"" + o[0].substr(0, 40) + "\"");
      const auto off = cur.values(n, o[1], binary, field + " OFFSETS");
      const auto k = expect_line(2, field + " CONNECTIVITY");
      if (upper(k[0]) != "CONNECTIVITY") fail(where, field, "expected CONNECTIVITY, found \"" + k[0].substr(0, 40) + "\"");
      const auto conn = cur.values(size, k[1], binary, field + " CONNECTIVITY");
      if (n == 0) return c;
      if (off[0] != 0) fail(where, field + " OFFSETS", "the first offset is not 0");
      for (std::int64_t i = 1; i < n; ++i) {
        const double o1 = off[static_cast<std::size_t>(i)];
        if (!(o1 >= off[static_cast<std::size_t>(i - 1)] && o1 <= static_cast<double>(size)))
          fail(where, field + " OFFSETS", "offset " + std::to_string(i) + " is out of order or beyond the connectivity");
        c.offsets.push_back(static_cast<std::int64_t>(o1));
      }
      if (c.offsets.back() != size) fail(where, field + " OFFSETS", "the last offset is not the connectivity's size");
      c.connectivity.assign(conn.begin(), conn.end());
    } else {
      // size integers: each cell's point count, then its points.
      const auto v = cur.values(size, "int", binary, field);
      std::size_t p = 0;
      for (std::int64_t i = 0; i < n; ++i) {
        if (p >= v.size()) fail(where, field, "cell " + std::to_string(i) + " lies beyond the declared size");
        const double k = v[p++];
        if (!(k >= 0 && k <= static_cast<double>(v.size() - p)))
          fail(where, field, "cell " + std::to_string(i) + " declares " + std::to_string(static_cast<std::int64_t>(k)) +
                                 " points, beyond the declared size");
        c.connectivity.insert(c.connectivity.end(), v.begin() + static_cast<std::ptrdiff_t>(p),
                              v.begin() + static_cast<std::ptrdiff_t>(p + static_cast<std::size_t>(k)));
        p += static_cast<std::size_t>(k);
        c.offsets.push_back(static_cast<std::int64_t>(c.connectivity.size()));
      }
      if (p != v.size()) fail(where, field, "the cells use " + std::to_string(p) + " of the " + std::to_string(size) + " declared integers");
    }
    return c;
  }

  // An attribute's values for `tuples` tuples of `components`; a cell label array is kept.
  void attribute(const std::string& name, std::int64_t tuples, std::int64_t components, const std::string& type,
                 bool cell, const std::string& field) {
    if (components < 1 || components > 64) fail(where, field, std::to_string(components) + " components");
    if (tuples > limits.max_elements) fail(where, field, "too many tuples");
    auto v = cur.values(tuples * components, type, binary, field);
    if (!cell || components != 1) return;
    if (name == "FaceLabel") face_label_values = std::move(v);
    else if (name == "ModelFaceID" || name == "CellEntityIds") face_group_values = std::move(v);
  }

  void skip_metadata() {
    // METADATA, then INFORMATION/COMPONENT_NAMES blocks, ended by a blank line.
    while (!cur.at_end()) {
      const std::string_view l = cur.raw_line();
      if (std::all_of(l.begin(), l.end(), [](char ch) { return std::isspace(static_cast<unsigned char>(ch)); })) return;
    }
  }

  void data_section(std::int64_t tuples, bool cell) {
    const std::string kind = cell ? "CELL_DATA" : "POINT_DATA";
    while (!cur.at_end()) {
      // Peek: the next keyword may end this section.
      LegacyCursor saved = cur;
      const auto t = split(cur.line());
      if (t.empty()) return;
      const std::string kw = upper(t[0]);
      const std::string field = kind + " " + t[0] + (t.size() > 1 ? " " + t[1] : "");
      if (kw == "POINT_DATA" || kw == "CELL_DATA") {
        cur = saved;
        return;
      }
      if (kw == "METADATA") {
        skip_metadata();
      } else if (kw == "SCALARS") {
        if (t.size() < 3) fail(where, field, "expected \"SCALARS name type [components]\"");
        const std::int64_t comps = t.size() > 3 ? count_of(t[3], where, field, 64) : 1;
        // LOOKUP_TABLE is optional in files of version 5 and later.
        LegacyCursor before_table = cur;
        const auto lt = split(cur.line());
        if (lt.empty() || upper(lt[0]) != "LOOKUP_TABLE") cur = before_table;
        attribute(t[1], tuples, comps, t[2], cell, field);
      } else if (kw == "NORMALS" || kw == "VECTORS") {
        if (t.size() < 3) fail(where, field, "expected \"" + t[0] + " name type\"");
        auto v = cur.values(tuples * 3, t[2], binary, field);
        if (kw == "NORMALS" && !cell) normals = std::move(v);
      } else if (kw == "TENSORS") {
        if (t.size() < 3) fail(where, field, "expected \"TENSORS name type\"");
        cur.values(tuples * 9, t[2], binary, field);
      } else if (kw == "TEXTURE_COORDINATES") {
        if (t.size() < 4) fail(where, field, "expected \"TEXTURE_COORDINATES name dim type\"");
        cur.values(tuples * count_of(t[2], where, field, 3), t[3], binary, field);
      } else if (kw == "COLOR_SCALARS") {
        if (t.size() < 3) fail(where, field, "expected \"COLOR_SCALARS name components\"");
        cur.values(tuples * count_of(t[2], where, field, 4), binary ? "unsigned_char" : "float", binary, field);
      } else if (kw == "LOOKUP_TABLE") {
        if (t.size() < 3) fail(where, field, "expected \"LOOKUP_TABLE name size\"");
        const std::int64_t n = count_of(t[2], where, field, limits.max_elements);
        cur.values(n * 4, binary ? "unsigned_char" : "float", binary, field);
      } else if (kw == "FIELD") {
        if (t.size() < 3) fail(where, field, "expected \"FIELD name arrays\"");
        const std::int64_t arrays = count_of(t[2], where, field, 4096);
        for (std::int64_t a = 0; a < arrays; ++a) {
          auto h = split(cur.line());
          if (!h.empty() && upper(h[0]) == "METADATA") {
            skip_metadata();
            h = split(cur.line());
          }
          if (h.size() < 4) fail(where, field, "array " + std::to_string(a) + ": expected \"name components tuples type\"");
          const std::string af = kind + " FIELD " + h[0];
          const std::int64_t comps = count_of(h[1], where, af + " components", 64);
          const std::int64_t n = count_of(h[2], where, af + " tuples", limits.max_elements);
          if (upper(h[3]) == "STRING" || upper(h[3]) == "UTF8_STRING") fail(where, af, "string arrays are not read");
          if (n != tuples) fail(where, af, std::to_string(n) + " tuples for " + std::to_string(tuples) + " " + (cell ? "cells" : "points"));
          attribute(h[0], n, comps, h[3], cell, af);
        }
      } else {
        cur = saved;
        return;
      }
    }
  }

  void parse() {
    const std::string_view first = cur.raw_line();
    constexpr std::string_view magic = "# vtk DataFile Version";
    if (first.substr(0, magic.size()) != magic) fail(where, "header", "not a legacy VTK file (no \"# vtk DataFile Version\")");
    const std::string version(first.substr(magic.size()));
    const auto vt = split(version);
    if (vt.empty() || !std::isdigit(static_cast<unsigned char>(vt[0][0]))) fail(where, "header", "no file version");
    major = vt[0][0] - '0';
    title_ = std::string(cur.raw_line());
    const std::string format = upper(cur.line());
    if (format == "BINARY") binary = true;
    else if (format != "ASCII") fail(where, "format", "\"" + format.substr(0, 40) + "\" is neither ASCII nor BINARY");
    const auto ds = expect_line(2, "DATASET");
    if (upper(ds[0]) != "DATASET") fail(where, "DATASET", "expected DATASET, found \"" + ds[0].substr(0, 40) + "\"");
    if (upper(ds[1]) != "POLYDATA") fail(where, "DATASET", "\"" + ds[1].substr(0, 40) + "\" is not POLYDATA (a surface)");
    while (!cur.at_end()) {
      const auto t = split(cur.line());
      if (t.empty()) break;
      const std::string kw = upper(t[0]);
      if (kw == "POINTS") {
        if (t.size() < 3) fail(where, "POINTS", "expected \"POINTS n type\"");
        npoints = count_of(t[1], where, "POINTS", limits.max_elements);
        points = cur.values(npoints * 3, t[2], binary, "POINTS");
      } else if (kw == "VERTICES") {
        verts = read_cells(t);
      } else if (kw == "LINES") {
        lines = read_cells(t);
      } else if (kw == "POLYGONS") {
        polys = read_cells(t);
      } else if (kw == "TRIANGLE_STRIPS") {
        strips = read_cells(t);
      } else if (kw == "METADATA") {
        skip_metadata();
      } else if (kw == "FIELD") {
        // Field data of the data set (names, times): read over.
        if (t.size() < 3) fail(where, "FIELD", "expected \"FIELD name arrays\"");
        const std::int64_t arrays = count_of(t[2], where, "FIELD", 4096);
        for (std::int64_t a = 0; a < arrays; ++a) {
          const auto h = expect_line(4, "FIELD array");
          const std::int64_t comps = count_of(h[1], where, "FIELD " + h[0], 64);
          const std::int64_t n = count_of(h[2], where, "FIELD " + h[0], limits.max_elements);
          if (upper(h[3]) == "STRING") fail(where, "FIELD " + h[0], "string arrays are not read");
          cur.values(comps * n, h[3], binary, "FIELD " + h[0]);
        }
      } else if (kw == "POINT_DATA" || kw == "CELL_DATA") {
        if (t.size() < 2) fail(where, kw, "expected \"" + kw + " n\"");
        const std::int64_t n = count_of(t[1], where, kw, limits.max_elements);
        if (kw == "POINT_DATA" && n != npoints)
          fail(where, "POINT_DATA", std::to_string(n) + " tuples for " + std::to_string(npoints) + " points");
        if (kw == "CELL_DATA") ncells_declared = n;
        data_section(n, kw == "CELL_DATA");
      } else {
        fail(where, t[0].substr(0, 40), "unknown keyword");
      }
    }
    if (npoints < 0) fail(where, "POINTS", "missing");
  }

  std::string title_;
};

}  // namespace

TaggedMesh read_vtk_legacy(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const std::string bytes = read_file_bytes(path, limits.max_bytes);
  LegacyParser p(bytes, where, limits);
  p.parse();
  TaggedMesh t;
  t.tag = find_space_tag(p.title_);
  if (p.npoints > std::numeric_limits<std::int32_t>::max()) fail(where, "POINTS", "too many points for 32-bit indices");
  t.mesh.vertices.resize(static_cast<std::size_t>(p.npoints));
  for (std::size_t i = 0; i < t.mesh.vertices.size(); ++i)
    t.mesh.vertices[i] = {p.points[3 * i], p.points[3 * i + 1], p.points[3 * i + 2]};
  if (!p.normals.empty()) {
    t.mesh.vertex_normals.resize(t.mesh.vertices.size());
    for (std::size_t i = 0; i < t.mesh.vertices.size(); ++i)
      t.mesh.vertex_normals[i] = {p.normals[3 * i], p.normals[3 * i + 1], p.normals[3 * i + 2]};
  }
  const Cells* sections[] = {&p.verts, &p.lines, &p.polys, &p.strips};
  for (const Cells* c : sections)
    for (std::int64_t v : c->connectivity)
      if (v < 0 || v >= p.npoints)
        fail(where, c == &p.strips ? "TRIANGLE_STRIPS" : c == &p.polys ? "POLYGONS" : c == &p.lines ? "LINES" : "VERTICES",
             "point index " + std::to_string(v) + " of " + std::to_string(p.npoints) + " points");
  const std::int64_t ncells = static_cast<std::int64_t>(p.verts.count() + p.lines.count() + p.polys.count() + p.strips.count());
  if (p.ncells_declared >= 0 && p.ncells_declared != ncells)
    fail(where, "CELL_DATA", std::to_string(p.ncells_declared) + " tuples for " + std::to_string(ncells) + " cells");

  // Triangles, each with the index of the cell it comes from.
  std::vector<std::int64_t> cell_of;
  const std::int64_t first_poly = static_cast<std::int64_t>(p.verts.count() + p.lines.count());
  for (std::size_t i = 0; i < p.polys.count(); ++i) {
    const auto b = p.polys.offsets[i], e = p.polys.offsets[i + 1];
    if (e - b < 3) fail(where, "POLYGONS", "cell " + std::to_string(i) + " has " + std::to_string(e - b) + " points");
    const auto& s = p.polys.connectivity;
    for (auto k = b + 1; k + 1 < e; ++k) {
      t.mesh.faces.push_back({static_cast<std::int32_t>(s[b]), static_cast<std::int32_t>(s[k]), static_cast<std::int32_t>(s[k + 1])});
      cell_of.push_back(first_poly + static_cast<std::int64_t>(i));
    }
  }
  const std::int64_t first_strip = first_poly + static_cast<std::int64_t>(p.polys.count());
  for (std::size_t i = 0; i < p.strips.count(); ++i) {
    const auto b = p.strips.offsets[i], e = p.strips.offsets[i + 1];
    const auto& s = p.strips.connectivity;
    // Strip (p0 p1 p2 p3 ...) is triangles (p0 p1 p2), (p2 p1 p3), ...: every other one reversed
    // so that all keep the strip's orientation.
    for (auto k = b; k + 2 < e; ++k) {
      const auto a = static_cast<std::int32_t>(s[k]), c1 = static_cast<std::int32_t>(s[k + 1]),
                 c2 = static_cast<std::int32_t>(s[k + 2]);
      t.mesh.faces.push_back((k - b) % 2 == 0 ? std::array<std::int32_t, 3>{a, c1, c2} : std::array<std::int32_t, 3>{c1, a, c2});
      cell_of.push_back(first_strip + static_cast<std::int64_t>(i));
    }
  }
  if (static_cast<std::int64_t>(t.mesh.faces.size()) > limits.max_elements)
    fail(where, "POLYGONS", "more triangles than the limit of " + std::to_string(limits.max_elements));
  auto per_face = [&](const std::vector<double>& values, const char* name, std::vector<std::int32_t>& out) {
    if (values.empty()) return;
    out.reserve(cell_of.size());
    for (std::int64_t c : cell_of) {
      const double v = values[static_cast<std::size_t>(c)];
      if (!(v >= std::numeric_limits<std::int32_t>::min() && v <= std::numeric_limits<std::int32_t>::max()) || v != std::floor(v))
        fail(where, std::string("CELL_DATA ") + name, "value of cell " + std::to_string(c) + " is not an Int32");
      out.push_back(static_cast<std::int32_t>(v));
    }
  };
  per_face(p.face_label_values, "FaceLabel", t.mesh.face_labels);
  per_face(p.face_group_values, "ModelFaceID/CellEntityIds", t.mesh.face_groups);
  return t;
}

namespace {

void append_be(std::string& out, std::uint64_t u, int size) {
  for (int i = size - 1; i >= 0; --i) out += static_cast<char>((u >> (8 * i)) & 0xFF);
}

}  // namespace

void write_vtk_legacy(const std::filesystem::path& path, const SurfaceMesh& mesh, Frame frame, bool binary) {
  std::string out = "# vtk DataFile Version 4.2\nendoproto SPACE=";
  out += frame_name(frame);
  out += binary ? "\nBINARY\n" : "\nASCII\n";
  out += "DATASET POLYDATA\nPOINTS " + std::to_string(mesh.vertices.size()) + " double\n";
  auto number = [&](double v) {
    if (binary) append_be(out, std::bit_cast<std::uint64_t>(v), 8);
    else append_number(out, v);
  };
  auto integer = [&](std::int32_t v) {
    if (binary) append_be(out, static_cast<std::uint32_t>(v), 4);
    else out += std::to_string(v);
  };
  auto separator = [&](bool end_of_line) {
    if (!binary) out += end_of_line ? '\n' : ' ';
  };
  for (const auto& v : mesh.vertices)
    for (int c = 0; c < 3; ++c) {
      number(v[c]);
      separator(c == 2);
    }
  if (binary) out += '\n';
  out += "POLYGONS " + std::to_string(mesh.faces.size()) + " " + std::to_string(4 * mesh.faces.size()) + "\n";
  for (const auto& f : mesh.faces) {
    integer(3);
    separator(false);
    for (int c = 0; c < 3; ++c) {
      integer(f[c]);
      separator(c == 2);
    }
  }
  if (binary) out += '\n';
  auto labels = [&](const char* name, const std::vector<std::int32_t>& l) {
    out += std::string("SCALARS ") + name + " int 1\nLOOKUP_TABLE default\n";
    for (std::int32_t v : l) {
      integer(v);
      separator(true);
    }
    if (binary) out += '\n';
  };
  if (!mesh.face_labels.empty() || !mesh.face_groups.empty()) {
    out += "CELL_DATA " + std::to_string(mesh.faces.size()) + "\n";
    if (!mesh.face_labels.empty()) labels("FaceLabel", mesh.face_labels);
    if (!mesh.face_groups.empty()) labels("ModelFaceID", mesh.face_groups);
  }
  if (!mesh.vertex_normals.empty()) {
    out += "POINT_DATA " + std::to_string(mesh.vertices.size()) + "\nNORMALS Normals double\n";
    for (const auto& n : mesh.vertex_normals)
      for (int c = 0; c < 3; ++c) {
        number(n[c]);
        separator(c == 2);
      }
    if (binary) out += '\n';
  }
  write_file_atomic(path, out);
}

}  // namespace endoproto::mesh_formats
