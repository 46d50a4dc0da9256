// MetaImage (.mha with LOCAL data, .mhd with a separate .raw/.zraw file), as ITK's MetaIO writes it.
//
// Geometry: MetaImage is LPS, the project frame, so no conversion is needed. TransformMatrix lists
// the direction matrix one AXIS at a time: values [3a, 3a+1, 3a+2] are column a (the LPS direction
// of index axis a). This is how ITK's MetaImageIO reads and writes it (transformMatrix[a * N + r] =
// GetDirection(a)[r]); the order only matters for non-symmetric matrices.
// AnatomicalOrientation is informational and ignored on reading: real files carry codes that
// disagree with their matrix, and the matrix is what ITK uses.
#include <Eigen/Core>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/volume_io/raw_voxels.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "formats/zlib_codec.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

// Bytes read first for the header; MetaImage headers are a few hundred bytes.
constexpr std::int64_t kHeadBytes = std::int64_t{1} << 16;

struct MetaHeader {
  std::vector<std::pair<std::string, std::string>> fields;
  size_t data_offset = 0;  // first byte after the ElementDataFile line

  const std::string* get(std::string_view key) const {
    for (const auto& [k, v] : fields)
      if (iequals(k, key)) return &v;
    return nullptr;
  }
};

// The keys this reader interprets (ITK's spellings and aliases). Every other key is metadata
// that ITK and SimpleITK copy into the header - a converted NIfTI's "dim[0]", "pixdim[1]",
// "srow_x", "qform_code_name", "ITK_FileNotes" with free text, "ITK_InputFilterName" - which ITK
// reads and ignores, and so do we.
constexpr std::string_view kKnownKeys[] = {
    "ObjectType", "NDims", "DimSize", "ElementSpacing", "ElementSize", "Offset", "Origin", "Position",
    "TransformMatrix", "Rotation", "Orientation", "ElementType", "ElementNumberOfChannels", "BinaryData",
    "BinaryDataByteOrderMSB", "ElementByteOrderMSB", "CompressedData", "CompressedDataSize", "HeaderSize",
    "ElementDataFile"};

bool known_key(std::string_view key) {
  return std::any_of(std::begin(kKnownKeys), std::end(kKnownKeys), [&](std::string_view k) { return iequals(k, key); });
}

// A header line is "Key = Value": a key of printable ASCII (any name: brackets, dots, spaces),
// then a value without control characters (tabs allowed; bytes past ASCII allowed, for free text
// in UTF-8). A line that is not - binary bytes, a file of another kind - ends the parse with an
// error naming the line.
bool header_line_ok(std::string_view key, std::string_view value) {
  if (key.empty()) return false;
  for (const char c : key)
    if (!std::isprint(static_cast<unsigned char>(c))) return false;
  for (const char c : value) {
    const auto u = static_cast<unsigned char>(c);
    if ((u < 0x20 && c != '\t') || u == 0x7f) return false;
  }
  return true;
}

MetaHeader parse_header(std::string_view bytes, const std::string& where) {
  MetaHeader h;
  size_t pos = 0;
  int line_no = 0;
  while (pos < bytes.size()) {
    size_t end = bytes.find('\n', pos);
    if (end == std::string_view::npos) end = bytes.size();
    const std::string_view line = trim(bytes.substr(pos, end - pos));
    ++line_no;
    pos = std::min(end + 1, bytes.size());
    if (line.empty()) continue;
    const size_t eq = line.find('=');
    const std::string_view key = eq == std::string_view::npos ? std::string_view{} : trim(line.substr(0, eq));
    const std::string_view value = eq == std::string_view::npos ? std::string_view{} : trim(line.substr(eq + 1));
    if (!header_line_ok(key, value))
      fail(where, "header",
           "line " + std::to_string(line_no) + " is not 'Key = Value' (not a MetaImage header?)");
    if (!known_key(key)) continue;
    // A key given twice has no defined meaning; refusing it beats guessing which one counts.
    if (h.get(key)) fail(where, key, "given twice");
    h.fields.emplace_back(std::string(key), std::string(value));
    if (iequals(key, "ElementDataFile")) {
      h.data_offset = pos;
      return h;
    }
  }
  fail(where, "ElementDataFile", "missing (it must end the header)");
}

bool parse_bool(const std::string& text, const std::string& where, std::string_view field) {
  if (iequals(text, "true") || text == "1") return true;
  if (iequals(text, "false") || text == "0") return false;
  fail(where, field, quote(text) + " is not True or False");
}

struct MetTypeName {
  const char* name;
  ElementType type;
};
constexpr MetTypeName kMetTypes[] = {
    {"MET_UCHAR", ElementType::UInt8},   {"MET_CHAR", ElementType::Int8},
    {"MET_SHORT", ElementType::Int16},   {"MET_USHORT", ElementType::UInt16},
    {"MET_INT", ElementType::Int32},     {"MET_UINT", ElementType::UInt32},
    {"MET_FLOAT", ElementType::Float32}, {"MET_DOUBLE", ElementType::Float64},
};

const char* met_type_name(PixelType t) {
  switch (t) {
    case PixelType::UInt8: return "MET_UCHAR";
    case PixelType::Int16: return "MET_SHORT";
    case PixelType::UInt16: return "MET_USHORT";
    case PixelType::Float32: return "MET_FLOAT";
  }
  return "MET_OTHER";
}

// ITK's three-letter code: for each index axis, the patient side it runs FROM (LPS identity ->
// "RAI"). Axes are matched to patient axes greedily by the largest cosine, so an oblique matrix
// still gets three distinct letters.
std::string orientation_code(const Eigen::Matrix3d& d) {
  std::string code = "???";
  bool row_used[3] = {false, false, false}, col_used[3] = {false, false, false};
  for (int step = 0; step < 3; ++step) {
    int br = -1, bc = -1;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        if (!row_used[r] && !col_used[c] && (br < 0 || std::abs(d(r, c)) > std::abs(d(br, bc)))) {
          br = r;
          bc = c;
        }
    row_used[br] = col_used[bc] = true;
    static const char kFrom[3][2] = {{'R', 'L'}, {'A', 'P'}, {'I', 'S'}};
    code[bc] = kFrom[br][d(br, bc) >= 0 ? 0 : 1];
  }
  return code;
}

std::string join(const double* x, int n) {
  std::string s;
  for (int a = 0; a < n; ++a) {
    if (a) s += ' ';
    s += format_double(x[a]);
  }
  return s;
}

}  // namespace

Volume read_metaimage(const fs::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  // The header from the file's first bytes when it ends there: raw LOCAL voxels are then read
  // straight into the volume, and the file is never copied whole into memory.
  FileHead head = read_file_head(path, kHeadBytes, limits.max_bytes);
  const MetaHeader h = header_from_head<MetaHeader>(head, path, limits.max_bytes, [&](std::string_view bytes) {
    MetaHeader parsed = parse_header(bytes, where);
    const bool ended = parsed.data_offset < bytes.size();  // its last line ended inside the bytes
    return std::pair{std::move(parsed), ended};
  });

  if (const auto* type = h.get("ObjectType"); type && !iequals(*type, "Image"))
    fail(where, "ObjectType", quote(*type) + " is not an Image");
  const auto* ndims_text = h.get("NDims");
  if (!ndims_text) fail(where, "NDims", "missing");
  const auto ndims_v = parse_ints(*ndims_text, 1, where, "NDims");
  const std::int64_t nd = ndims_v[0];
  if (nd >= 4) fail(where, "NDims", std::to_string(nd) + "D images are not supported (3D volumes only)");
  if (nd < 2) fail(where, "NDims", std::to_string(nd) + " (expected 2 or 3)");
  const size_t n = static_cast<size_t>(nd);

  ImageGeometry g;
  const auto* dims_text = h.get("DimSize");
  if (!dims_text) fail(where, "DimSize", "missing");
  const auto dims = parse_ints(*dims_text, n, where, "DimSize");
  for (size_t a = 0; a < n; ++a) g.size[a] = dims[a];
  g.size[2] = n == 3 ? dims[2] : 1;

  std::string spacing_field = "ElementSpacing";
  const auto* spacing_text = h.get("ElementSpacing");
  if (!spacing_text) {
    spacing_text = h.get("ElementSize");
    spacing_field = "ElementSize";
  }
  if (spacing_text) {
    const auto s = parse_doubles(*spacing_text, n, where, spacing_field);
    for (size_t a = 0; a < n; ++a) g.spacing_mm[a] = s[a];
  }

  std::string origin_field = "Offset";
  for (const char* key : {"Offset", "Origin", "Position"}) {
    if (const auto* t = h.get(key)) {
      origin_field = key;
      const auto o = parse_doubles(*t, n, where, key);
      for (size_t a = 0; a < n; ++a) g.origin_mm[a] = o[a];
      break;
    }
  }

  std::string direction_field = "TransformMatrix";
  for (const char* key : {"TransformMatrix", "Rotation", "Orientation"}) {
    if (const auto* t = h.get(key)) {
      direction_field = key;
      const auto m = parse_doubles(*t, n * n, where, key);
      for (size_t a = 0; a < n; ++a)
        for (size_t r = 0; r < n; ++r) g.direction(static_cast<int>(r), static_cast<int>(a)) = m[a * n + r];
      break;
    }
  }
  validate_geometry(g, where, limits, {"DimSize", spacing_field, origin_field, direction_field});

  const auto* type_text = h.get("ElementType");
  if (!type_text) fail(where, "ElementType", "missing");
  const MetTypeName* met = nullptr;
  for (const auto& t : kMetTypes)
    if (*type_text == t.name) met = &t;
  if (!met)
    fail(where, "ElementType",
         quote(*type_text) + " is not supported (MET_UCHAR, MET_CHAR, MET_SHORT, MET_USHORT, MET_INT, "
                            "MET_UINT, MET_FLOAT, MET_DOUBLE)");
  if (const auto* ch = h.get("ElementNumberOfChannels")) {
    const auto c = parse_ints(*ch, 1, where, "ElementNumberOfChannels");
    if (c[0] != 1) fail(where, "ElementNumberOfChannels", std::to_string(c[0]) + " channels (scalar images only)");
  }
  if (const auto* b = h.get("BinaryData"); b && !parse_bool(*b, where, "BinaryData"))
    fail(where, "BinaryData", "ASCII voxel data is not supported");
  bool msb = false;
  for (const char* key : {"BinaryDataByteOrderMSB", "ElementByteOrderMSB"})
    if (const auto* t = h.get(key)) msb = parse_bool(*t, where, key);
  bool compressed = false;
  if (const auto* t = h.get("CompressedData")) compressed = parse_bool(*t, where, "CompressedData");
  std::int64_t compressed_size = -1;
  if (const auto* t = h.get("CompressedDataSize")) {
    compressed_size = parse_ints(*t, 1, where, "CompressedDataSize")[0];
    if (compressed_size < 0) fail(where, "CompressedDataSize", "is negative");
  }
  std::int64_t header_size = 0;
  if (const auto* t = h.get("HeaderSize")) {
    header_size = parse_ints(*t, 1, where, "HeaderSize")[0];
    if (header_size < -1) fail(where, "HeaderSize", "is negative");
    if (header_size == -1 && compressed)
      fail(where, "HeaderSize", "-1 (data at the end of the file) cannot be used with compressed data");
  }

  const std::int64_t need = voxel_data_bytes(g, element_bytes(met->type), limits, where, "DimSize");

  // The data: after the header, or in a file named relative to the header's folder.
  const std::string& data_file = *h.get("ElementDataFile");
  std::string detached_bytes;
  std::string_view data;
  std::string in_file;  // appended to truncation errors in a separate data file
  // Raw voxels stored as the volume holds them are read straight into it.
  const bool as_is = !compressed && stored_as_is(met->type, msb);
  if (iequals(data_file, "LOCAL")) {
    if (as_is)
      return read_voxels_in_place(g, met->type, path, static_cast<std::int64_t>(h.data_offset), head.file_size,
                                  header_size, "HeaderSize", where);
    if (!head.whole()) head.bytes = read_file_bytes(path, limits.max_bytes);
    data = std::string_view(head.bytes).substr(h.data_offset);
  } else {
    if (data_file.empty()) fail(where, "ElementDataFile", "is empty");
    if (iequals(data_file, "LIST") || data_file.find('%') != std::string::npos ||
        split_whitespace(data_file).size() > 1)
      fail(where, "ElementDataFile", quote(data_file) + ": multi-file data is not supported");
    fs::path data_path = data_file;
    if (data_path.is_relative()) data_path = path.parent_path() / data_path;
    std::error_code ec;
    if (!fs::exists(data_path, ec))
      fail(where, "ElementDataFile", "data file " + quote(data_path.string()) + " does not exist");
    in_file = " in " + data_path.string();
    try {
      if (as_is)
        return read_voxels_in_place(g, met->type, data_path, 0, read_file_head(data_path, 0, limits.max_bytes).file_size,
                                    header_size, "HeaderSize", where, in_file);
      detached_bytes = read_file_bytes(data_path, limits.max_bytes);
    } catch (const FormatError& e) {
      if (!e.field().empty()) throw;  // about the data, already naming the header and the data file
      fail(where, "ElementDataFile", e.what());
    }
    data = detached_bytes;
  }

  const std::int64_t present = static_cast<std::int64_t>(data.size());
  if (header_size == -1) {
    require_bytes(where, "data", need, present, in_file);
    data.remove_prefix(static_cast<size_t>(present - need));
  } else if (header_size > 0) {
    if (header_size > present) fail(where, "HeaderSize", std::to_string(header_size) + " bytes exceed the data" + in_file);
    data.remove_prefix(static_cast<size_t>(header_size));
  }

  if (!compressed) {
    require_bytes(where, "data", need, static_cast<std::int64_t>(data.size()), in_file);
    return decode_voxels(g, data, met->type, msb, where, "data");
  }
  if (compressed_size >= 0) {
    require_bytes(where, "data", compressed_size, static_cast<std::int64_t>(data.size()),
                  " of compressed data (CompressedDataSize)" + in_file);
    data = data.substr(0, static_cast<size_t>(compressed_size));
  }
  require_inflatable(where, "data", static_cast<std::int64_t>(data.size()), need);
  const std::string raw = inflate_bytes(data, need, limits.max_bytes, where, "data");
  return decode_voxels(g, raw, met->type, msb, where, "data");
}

void write_metaimage(const fs::path& path, const Volume& v, bool compress) {
  const std::string where = path.string();
  validate_volume(v, where);
  const ImageGeometry& g = v.geometry;
  std::string swapped;
  const std::string_view raw = voxel_bytes_le(v, swapped);
  const std::string payload = compress ? deflate_zlib(raw) : std::string();
  const std::string_view data = compress ? std::string_view(payload) : raw;

  double matrix[9];
  for (int a = 0; a < 3; ++a)
    for (int r = 0; r < 3; ++r) matrix[a * 3 + r] = g.direction(r, a);
  const double dims[3] = {double(g.size[0]), double(g.size[1]), double(g.size[2])};

  const bool detached = file_extension(path) == ".mhd";
  const fs::path data_name = path.stem().string() + (compress ? ".zraw" : ".raw");

  std::string header;
  header += "ObjectType = Image\n";
  header += "NDims = 3\n";
  header += "BinaryData = True\n";
  header += "BinaryDataByteOrderMSB = False\n";
  header += std::string("CompressedData = ") + (compress ? "True" : "False") + "\n";
  if (compress) header += "CompressedDataSize = " + std::to_string(data.size()) + "\n";
  header += "TransformMatrix = " + join(matrix, 9) + "\n";
  header += "Offset = " + join(g.origin_mm.data(), 3) + "\n";
  header += "CenterOfRotation = 0 0 0\n";
  header += "AnatomicalOrientation = " + orientation_code(g.direction) + "\n";
  header += "ElementSpacing = " + join(g.spacing_mm.data(), 3) + "\n";
  header += "DimSize = " + join(dims, 3) + "\n";
  header += std::string("ElementType = ") + met_type_name(v.pixel_type()) + "\n";
  header += "ElementDataFile = " + (detached ? data_name.string() : std::string("LOCAL")) + "\n";

  if (detached) {
    // Data first: a header never names a data file that is not complete.
    write_file_atomic(path.parent_path() / data_name, data);
    write_file_atomic(path, header);
  } else {
    write_file_atomic(path, {header, data});
  }
}

}  // namespace endoproto
