// NRRD (.nrrd with attached data, .nhdr with a "data file:"), after the teem format definition.
//
// Frames: "space" names the world frame of "space origin" and "space directions". LPS is the
// project frame; RAS and LAS are converted by flipping the origin and the direction rows of the
// axes they reverse. "scanner-xyz" and "3D-right-handed" (and a bare "space dimension: 3") carry
// no anatomical meaning; they are taken as LPS (the identity map). Without any space
// field the grid is axis-aligned at the origin with "spacings" (default 1 mm); "space directions"
// without a named space are taken as 3D-right-handed.
// "byte skip" applies to the decompressed data for gzip, as teem does; "-1" (data at the end of
// the file) is for raw data only. Only scalar 3D volumes are read.
#include <Eigen/Core>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/volume_io/raw_voxels.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "formats/zlib_codec.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

// Bytes read first for the header; NRRD headers are a few hundred bytes.
constexpr std::int64_t kHeadBytes = std::int64_t{1} << 16;

struct NrrdHeader {
  std::vector<std::pair<std::string, std::string>> fields;
  std::vector<std::pair<std::string, std::string>> key_values;  // "key:=value" lines, in order
  bool has_attached_data = false;  // a blank line ended the header
  size_t data_offset = 0;          // first byte after that blank line

  const std::string* get(std::string_view key) const {
    for (const auto& [k, v] : fields)
      if (iequals(k, key)) return &v;
    return nullptr;
  }
  // A field given twice has no defined meaning; refusing it beats guessing which one counts.
  void add(std::string key, std::string value, const std::string& where) {
    if (get(key)) fail(where, key, "given twice");
    fields.emplace_back(std::move(key), std::move(value));
  }
};

NrrdHeader parse_header(std::string_view bytes, const std::string& where) {
  NrrdHeader h;
  size_t pos = bytes.find('\n');
  const std::string_view magic = trim(bytes.substr(0, pos == std::string_view::npos ? bytes.size() : pos));
  if (magic.size() != 8 || magic.substr(0, 7) != "NRRD000" || magic[7] < '1' || magic[7] > '5')
    fail(where, "magic", "the file does not start with NRRD0001..NRRD0005");
  pos = pos == std::string_view::npos ? bytes.size() : pos + 1;
  int line_no = 1;
  while (pos < bytes.size()) {
    size_t end = bytes.find('\n', pos);
    if (end == std::string_view::npos) end = bytes.size();
    std::string_view line = bytes.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ++line_no;
    pos = std::min(end + 1, bytes.size());
    if (line.empty()) {
      h.has_attached_data = true;
      h.data_offset = pos;
      return h;
    }
    if (line.front() == '#') continue;
    const size_t kv = line.find(":=");
    const size_t colon = line.find(": ");
    if (kv != std::string_view::npos && (colon == std::string_view::npos || kv < colon)) {
      h.key_values.emplace_back(std::string(line.substr(0, kv)), std::string(line.substr(kv + 2)));
      continue;
    }
    if (colon == std::string_view::npos) {
      if (line.back() == ':') {
        h.add(std::string(trim(line.substr(0, line.size() - 1))), std::string(), where);
        continue;
      }
      fail(where, "header", "line " + std::to_string(line_no) + " is not 'field: value'");
    }
    h.add(std::string(trim(line.substr(0, colon))), std::string(trim(line.substr(colon + 2))), where);
  }
  return h;  // end of file: a detached header
}

struct NrrdTypeName {
  const char* name;
  ElementType type;
};
constexpr NrrdTypeName kNrrdTypes[] = {
    {"signed char", ElementType::Int8},
    {"int8", ElementType::Int8},
    {"int8_t", ElementType::Int8},
    {"uchar", ElementType::UInt8},
    {"unsigned char", ElementType::UInt8},
    {"uint8", ElementType::UInt8},
    {"uint8_t", ElementType::UInt8},
    {"short", ElementType::Int16},
    {"short int", ElementType::Int16},
    {"signed short", ElementType::Int16},
    {"signed short int", ElementType::Int16},
    {"int16", ElementType::Int16},
    {"int16_t", ElementType::Int16},
    {"ushort", ElementType::UInt16},
    {"unsigned short", ElementType::UInt16},
    {"unsigned short int", ElementType::UInt16},
    {"uint16", ElementType::UInt16},
    {"uint16_t", ElementType::UInt16},
    {"int", ElementType::Int32},
    {"signed int", ElementType::Int32},
    {"int32", ElementType::Int32},
    {"int32_t", ElementType::Int32},
    {"uint", ElementType::UInt32},
    {"unsigned int", ElementType::UInt32},
    {"uint32", ElementType::UInt32},
    {"uint32_t", ElementType::UInt32},
    {"float", ElementType::Float32},
    {"double", ElementType::Float64},
};

const char* nrrd_type_name(PixelType t) {
  switch (t) {
    case PixelType::UInt8: return "uint8";
    case PixelType::Int16: return "int16";
    case PixelType::UInt16: return "uint16";
    case PixelType::Float32: return "float";
  }
  return "?";
}

// Sign flips taking the named space to LPS, or nullopt for a space this reader refuses.
std::optional<Eigen::Vector3d> space_to_lps(const std::string& space, const std::string& where) {
  const auto is = [&](std::initializer_list<const char*> names) {
    for (const char* n : names)
      if (iequals(space, n)) return true;
    return false;
  };
  if (is({"left-posterior-superior", "LPS", "scanner-xyz", "3D-right-handed"})) return Eigen::Vector3d(1, 1, 1);
  if (is({"right-anterior-superior", "RAS"})) return Eigen::Vector3d(-1, -1, 1);
  if (is({"left-anterior-superior", "LAS"})) return Eigen::Vector3d(1, -1, 1);
  if (is({"right-anterior-superior-time", "RAST", "left-anterior-superior-time", "LAST",
          "left-posterior-superior-time", "LPST", "scanner-xyz-time", "3D-right-handed-time",
          "3D-left-handed-time"}))
    fail(where, "space", quote(space) + " has a time axis (3D volumes only)");
  if (is({"3D-left-handed"})) fail(where, "space", "a left-handed space without anatomical meaning is not supported");
  return std::nullopt;
}

// "(a,b,c)" -> 3 numbers.
Eigen::Vector3d parse_vector(std::string_view text, const std::string& where, std::string_view field) {
  text = trim(text);
  if (text.size() < 2 || text.front() != '(' || text.back() != ')')
    fail(where, field, quote(text) + " is not a vector (x,y,z)");
  text = text.substr(1, text.size() - 2);
  Eigen::Vector3d v;
  int n = 0;
  size_t pos = 0;
  while (true) {
    const size_t comma = text.find(',', pos);
    const std::string_view token = trim(text.substr(pos, comma == std::string_view::npos ? text.size() - pos : comma - pos));
    const auto x = parse_double(token);
    if (!x || n == 3) fail(where, field, quote(text) + " is not a vector of 3 numbers");
    v[n++] = *x;
    if (comma == std::string_view::npos) break;
    pos = comma + 1;
  }
  if (n != 3) fail(where, field, quote(text) + " is not a vector of 3 numbers");
  return v;
}

// "space directions": one "(x,y,z)" or "none" per axis.
std::vector<std::optional<Eigen::Vector3d>> parse_directions(std::string_view text, const std::string& where) {
  std::vector<std::optional<Eigen::Vector3d>> out;
  size_t pos = 0;
  while (true) {
    while (pos < text.size() && std::isspace(static_cast<unsigned char>(text[pos]))) ++pos;
    if (pos == text.size()) break;
    if (text.substr(pos, 4) == "none") {
      out.emplace_back(std::nullopt);
      pos += 4;
    } else if (text[pos] == '(') {
      const size_t close = text.find(')', pos);
      if (close == std::string_view::npos) fail(where, "space directions", "unclosed '('");
      out.emplace_back(parse_vector(text.substr(pos, close - pos + 1), where, "space directions"));
      pos = close + 1;
    } else {
      fail(where, "space directions", "expected '(x,y,z)' or 'none' per axis");
    }
  }
  return out;
}

}  // namespace

namespace {

// `v` holds `layers` volumes of geometry `g` interleaved along i (element l of voxel n at
// n * layers + l): one volume each.
std::vector<Volume> split_layers(Volume v, const ImageGeometry& g, std::int64_t layers) {
  if (layers == 1) {
    v.geometry = g;
    std::vector<Volume> one;
    one.push_back(std::move(v));
    return one;
  }
  std::vector<Volume> out;
  const std::int64_t n = g.voxel_count();
  for (std::int64_t l = 0; l < layers; ++l) {
    Volume layer = make_volume(g, v.pixel_type());
    std::visit(
        [&](const auto& all) {
          auto& dst = std::get<std::decay_t<decltype(all)>>(layer.voxels);
          for (std::int64_t i = 0; i < n; ++i) dst[static_cast<size_t>(i)] = all[static_cast<size_t>(i * layers + l)];
        },
        v.voxels);
    out.push_back(std::move(layer));
  }
  return out;
}

// Most layers a 4D file may hold on its list axis (3D Slicer puts one layer per group of
// overlapping segments: a handful).
constexpr std::int64_t kMaxLayers = 256;

// One volume per element of a leading list axis (one volume for a 3D file), and the key/values.
// `allow_layers`: a 4D file whose first axis is a list is read, not refused.
NrrdLayers read_nrrd_file(const fs::path& path, const ReadLimits& limits, bool allow_layers) {
  const std::string where = path.string();
  // The header from the file's first bytes when it ends there: raw attached voxels are then read
  // straight into the volume, and the file is never copied whole into memory.
  FileHead head = read_file_head(path, kHeadBytes, limits.max_bytes);
  const NrrdHeader h = header_from_head<NrrdHeader>(head, path, limits.max_bytes, [&](std::string_view bytes) {
    NrrdHeader parsed = parse_header(bytes, where);
    // A blank line inside the bytes, not one cut at their end ("\r" of a "\r\n" pair), ended it.
    const bool ended = parsed.has_attached_data && parsed.data_offset < bytes.size();
    return std::pair{std::move(parsed), ended};
  });
  const auto require = [&](const char* key) -> const std::string& {
    const auto* v = h.get(key);
    if (!v) fail(where, key, "missing");
    return *v;
  };

  const std::int64_t dimension = parse_ints(require("dimension"), 1, where, "dimension")[0];
  const bool layered = allow_layers && dimension == 4;
  if (dimension >= 4 && !layered) fail(where, "dimension", std::to_string(dimension) + "D volumes are not supported");
  if (dimension != 3 && !layered) fail(where, "dimension", std::to_string(dimension) + " (3D volumes only)");
  const size_t nd = static_cast<size_t>(dimension), first = layered ? 1 : 0;  // first domain axis
  if (layered) {
    const auto* kinds = h.get("kinds");
    const auto k = kinds ? split_whitespace(*kinds) : std::vector<std::string_view>{};
    if (k.size() != 4 || !(iequals(k[0], "list") || iequals(k[0], "vector")))
      fail(where, "kinds", "a 4D file must have a list axis first (\"kinds: list domain domain domain\")");
  }

  const std::string& type_text = require("type");
  const NrrdTypeName* type = nullptr;
  for (const auto& t : kNrrdTypes)
    if (iequals(type_text, t.name)) type = &t;
  if (!type)
    fail(where, "type", quote(type_text) + " is not supported (8 to 32-bit integers, float, double)");

  ImageGeometry g;
  const auto sizes = parse_ints(require("sizes"), nd, where, "sizes");
  for (int a = 0; a < 3; ++a) g.size[a] = sizes[first + a];
  const std::int64_t layers = layered ? sizes[0] : 1;
  if (layers < 1 || layers > kMaxLayers)
    fail(where, "sizes", std::to_string(layers) + " layers on the list axis (1 to " + std::to_string(kMaxLayers) + ")");

  // World frame.
  std::optional<Eigen::Vector3d> flip;
  if (const auto* space = h.get("space")) {
    flip = space_to_lps(*space, where);
    if (!flip) fail(where, "space", quote(*space) + " is not supported (LPS, RAS, LAS, scanner-xyz, 3D-right-handed)");
  } else if (const auto* sd = h.get("space dimension")) {
    const auto n = parse_ints(*sd, 1, where, "space dimension")[0];
    if (n != 3) fail(where, "space dimension", std::to_string(n) + " (3 only)");
    flip = Eigen::Vector3d(1, 1, 1);
  } else if (h.get("space directions")) {
    flip = Eigen::Vector3d(1, 1, 1);  // directions without a named space: as 3D-right-handed
  }
  if (const auto* units = h.get("space units")) {
    for (auto u : split_whitespace(*units)) {
      if (u.size() >= 2 && u.front() == '"' && u.back() == '"') u = u.substr(1, u.size() - 2);
      if (!u.empty() && u != "mm")
        fail(where, "space units", quote(u) + ": only millimetres are supported");
    }
  }

  std::string spacing_field = "spacings", direction_field = "space directions";
  const auto* directions_text = h.get("space directions");
  if (flip && directions_text) {
    const auto dirs = parse_directions(*directions_text, where);
    if (dirs.size() != nd)
      fail(where, "space directions", "expected " + std::to_string(nd) + " axis entries, found " + std::to_string(dirs.size()));
    if (layered && dirs[0]) fail(where, "space directions", "the list axis must be 'none'");
    for (int a = 0; a < 3; ++a) {
      const auto& dir = dirs[first + a];
      if (!dir) fail(where, "space directions", "axis " + std::to_string(first + a) + " is 'none' (scalar 3D volumes only)");
      const double norm = dir->norm();
      if (!std::isfinite(norm) || norm <= 0.0)
        fail(where, "space directions", "axis " + std::to_string(a) + " vector is zero or not finite");
      g.spacing_mm[a] = norm;
      g.direction.col(a) = flip->cwiseProduct(*dir / norm);
    }
    spacing_field = "space directions";
  } else {
    if (flip && !directions_text) fail(where, "space directions", "missing (required with 'space')");
    if (const auto* sp = h.get("spacings")) {
      const auto s = parse_doubles(*sp, nd, where, "spacings");
      for (int a = 0; a < 3; ++a) g.spacing_mm[a] = s[first + a];
    }
  }
  if (flip) {
    if (const auto* origin = h.get("space origin"))
      g.origin_mm = flip->cwiseProduct(parse_vector(*origin, where, "space origin"));
  }
  validate_geometry(g, where, limits, {"sizes", spacing_field, "space origin", direction_field});

  // Encoding and byte order.
  const std::string& encoding = require("encoding");
  enum class Enc { Raw, Gzip, Ascii } enc;
  if (iequals(encoding, "raw")) enc = Enc::Raw;
  else if (iequals(encoding, "gzip") || iequals(encoding, "gz")) enc = Enc::Gzip;
  else if (iequals(encoding, "ascii") || iequals(encoding, "text") || iequals(encoding, "txt")) enc = Enc::Ascii;
  else if (iequals(encoding, "bzip2") || iequals(encoding, "bz2"))
    fail(where, "encoding", "bzip2 is not supported (re-save the file with raw or gzip encoding)");
  else
    fail(where, "encoding", quote(encoding) + " is not supported (raw, gzip, ascii)");
  bool big_endian = false;
  if (const auto* e = h.get("endian")) {
    if (iequals(*e, "big")) big_endian = true;
    else if (!iequals(*e, "little")) fail(where, "endian", quote(*e) + " is neither little nor big");
  } else if (enc != Enc::Ascii && element_bytes(type->type) > 1) {
    fail(where, "endian", "missing (required for multi-byte types)");
  }
  std::int64_t line_skip = 0, byte_skip = 0;
  if (const auto* t = h.get("line skip")) {
    line_skip = parse_ints(*t, 1, where, "line skip")[0];
    if (line_skip < 0) fail(where, "line skip", "is negative");
  }
  if (const auto* t = h.get("byte skip")) {
    byte_skip = parse_ints(*t, 1, where, "byte skip")[0];
    if (byte_skip < -1) fail(where, "byte skip", "is negative");
    if (byte_skip == -1 && enc != Enc::Raw) fail(where, "byte skip", "-1 is allowed with raw encoding only");
  }

  if (layers > 1 && g.voxel_count() > limits.max_voxels / layers)
    fail(where, "sizes", std::to_string(layers) + " layers of " + std::to_string(g.voxel_count()) +
                             " voxels exceed the limit of " + std::to_string(limits.max_voxels) + " voxels");
  // The layers interleaved (the list axis fastest) are decoded as one volume `layers` times
  // wider along i, then split.
  const ImageGeometry stored = [&] {
    ImageGeometry s = g;
    s.size[0] *= layers;
    return s;
  }();
  const auto result = [&](Volume v) {
    NrrdLayers out;
    out.key_values = h.key_values;
    out.layers = split_layers(std::move(v), g, layers);
    return out;
  };
  const std::int64_t need = voxel_data_bytes(g, element_bytes(type->type) * static_cast<int>(layers), limits, where, "sizes");

  // Data: attached after the blank line, or in "data file" relative to the header's folder.
  const std::string* data_file = h.get("data file");
  if (!data_file) data_file = h.get("datafile");
  std::string detached_bytes;
  std::string_view data;
  std::string in_file;
  // Raw voxels stored as the volume holds them are read straight into it.
  const bool as_is = enc == Enc::Raw && line_skip == 0 && stored_as_is(type->type, big_endian);
  if (data_file) {
    if (data_file->empty()) fail(where, "data file", "is empty");
    if (data_file->find('%') != std::string::npos || iequals(data_file->substr(0, 4), "LIST") ||
        split_whitespace(*data_file).size() > 1)
      fail(where, "data file", quote(*data_file) + ": multi-file data is not supported");
    fs::path data_path = *data_file;
    if (data_path.is_relative()) data_path = path.parent_path() / data_path;
    std::error_code ec;
    if (!fs::exists(data_path, ec))
      fail(where, "data file", "data file " + quote(data_path.string()) + " does not exist");
    in_file = " in " + data_path.string();
    try {
      if (as_is) {
        const std::int64_t size = read_file_head(data_path, 0, limits.max_bytes).file_size;
        return result(read_voxels_in_place(stored, type->type, data_path, 0, size, byte_skip, "byte skip", where, in_file));
      }
      detached_bytes = read_file_bytes(data_path, limits.max_bytes);
    } catch (const FormatError& e) {
      if (!e.field().empty()) throw;  // about the data, already naming the header and the data file
      fail(where, "data file", e.what());
    }
    data = detached_bytes;
  } else {
    if (!h.has_attached_data)
      fail(where, "data file", "missing (the header has no blank line before attached data and names no data file)");
    if (as_is)
      return result(read_voxels_in_place(stored, type->type, path, static_cast<std::int64_t>(h.data_offset), head.file_size,
                                  byte_skip, "byte skip", where));
    if (!head.whole()) head.bytes = read_file_bytes(path, limits.max_bytes);
    data = std::string_view(head.bytes).substr(h.data_offset);
  }

  for (std::int64_t l = 0; l < line_skip; ++l) {
    const size_t nl = data.find('\n');
    if (nl == std::string_view::npos) fail(where, "line skip", "the data has fewer than " + std::to_string(line_skip) + " lines" + in_file);
    data.remove_prefix(nl + 1);
  }

  if (enc == Enc::Raw) {
    const std::int64_t present = static_cast<std::int64_t>(data.size());
    if (byte_skip == -1) {
      require_bytes(where, "data", need, present, in_file);
      data.remove_prefix(static_cast<size_t>(present - need));
    } else if (byte_skip > 0) {
      if (byte_skip > present) fail(where, "byte skip", std::to_string(byte_skip) + " bytes exceed the data" + in_file);
      data.remove_prefix(static_cast<size_t>(byte_skip));
    }
    require_bytes(where, "data", need, static_cast<std::int64_t>(data.size()), in_file);
    return result(decode_voxels(stored, data, type->type, big_endian, where, "data"));
  }
  if (enc == Enc::Ascii) {
    if (byte_skip > static_cast<std::int64_t>(data.size()))
      fail(where, "byte skip", std::to_string(byte_skip) + " bytes exceed the data" + in_file);
    data.remove_prefix(static_cast<size_t>(byte_skip));
    return result(decode_ascii_voxels(stored, data, type->type, where, "data"));
  }
  if (byte_skip > limits.max_bytes - need) fail(where, "byte skip", "exceeds the size limit");
  require_inflatable(where, "data", static_cast<std::int64_t>(data.size()), byte_skip + need);
  const std::string raw = inflate_bytes(data, byte_skip + need, limits.max_bytes, where, "data");
  return result(decode_voxels(stored, std::string_view(raw).substr(static_cast<size_t>(byte_skip)), type->type, big_endian,
                       where, "data"));
}

}  // namespace

Volume read_nrrd(const fs::path& path, const ReadLimits& limits) {
  return std::move(read_nrrd_file(path, limits, false).layers.front());
}

NrrdLayers read_nrrd_layers(const fs::path& path, const ReadLimits& limits) {
  return read_nrrd_file(path, limits, true);
}


void write_nrrd(const fs::path& path, const Volume& v, bool compress) {
  const std::string where = path.string();
  validate_volume(v, where);
  const ImageGeometry& g = v.geometry;
  std::string swapped;
  const std::string_view raw = voxel_bytes_le(v, swapped);
  const std::string payload = compress ? deflate_gzip(raw) : std::string();
  const std::string_view data = compress ? std::string_view(payload) : raw;

  const auto vec = [](const Eigen::Vector3d& x) {
    std::string s = "(";
    s += format_double(x[0]);
    s += ',';
    s += format_double(x[1]);
    s += ',';
    s += format_double(x[2]);
    s += ')';
    return s;
  };
  const bool detached = file_extension(path) == ".nhdr";
  const fs::path data_name = path.stem().string() + (compress ? ".raw.gz" : ".raw");

  std::string header = "NRRD0004\n";
  header += std::string("type: ") + nrrd_type_name(v.pixel_type()) + "\n";
  header += "dimension: 3\n";
  header += "space: left-posterior-superior\n";
  header += "sizes: " + std::to_string(g.size[0]) + " " + std::to_string(g.size[1]) + " " +
            std::to_string(g.size[2]) + "\n";
  header += "space directions:";
  for (int a = 0; a < 3; ++a) {
    header += ' ';
    header += vec(g.direction.col(a) * g.spacing_mm[a]);
  }
  header += "\n";
  header += "kinds: domain domain domain\n";
  header += "endian: little\n";
  header += std::string("encoding: ") + (compress ? "gzip" : "raw") + "\n";
  header += "space origin: " + vec(g.origin_mm) + "\n";
  if (detached) {
    header += "data file: " + data_name.string() + "\n";
    // Data first: a header never names a data file that is not complete.
    write_file_atomic(path.parent_path() / data_name, data);
    write_file_atomic(path, header);
  } else {
    header += "\n";
    write_file_atomic(path, {header, data});
  }
}

}  // namespace endoproto
