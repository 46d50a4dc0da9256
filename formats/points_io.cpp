// Points from 3D Slicer markups, CSV and legacy .fcsv files (see points_io.hpp).
#include "formats/points_io.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <optional>
#include <string>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "formats/markups_json.hpp"
#include "formats/volume_io/raw_voxels.hpp"

namespace endoproto {

namespace {

using nlohmann::json;

// Files of points are small: a megabyte-scale bound on what is read keeps a wrong path (a
// scan named .csv) from being loaded whole.
constexpr std::int64_t kMaxPointsFileBytes = std::int64_t{256} << 20;

std::string line_field(std::size_t line) { return "line " + std::to_string(line); }

void add_point(std::vector<Eigen::Vector3d>& out, const Eigen::Vector3d& p, const std::string& where,
               const std::string& field) {
  if (!p.allFinite()) fail(where, field, "coordinates must be finite numbers");
  if (static_cast<std::int64_t>(out.size()) >= kMaxPointsInFile)
    fail(where, field, "more than " + std::to_string(kMaxPointsInFile) + " points");
  out.push_back(p);
}

std::vector<Eigen::Vector3d> read_mrk_points(const std::string& bytes, const std::string& where) {
  const json markups = parse_markups(bytes, where);
  std::vector<Eigen::Vector3d> out;
  for (std::size_t m = 0; m < markups.size(); ++m) {
    const json& mk = markups[m];
    const std::string mp = "markups[" + std::to_string(m) + "]";
    if (!mk.is_object()) fail(where, mp, "expected an object");
    const MarkupPlacement placement = markup_placement(mk, where, mp);
    const auto cps = mk.find("controlPoints");
    if (cps == mk.end()) continue;  // the schema's default: no points
    if (!cps->is_array()) fail(where, mp + ".controlPoints", "expected an array");
    for (std::size_t i = 0; i < cps->size(); ++i) {
      const json& cp = (*cps)[i];
      const std::string cpp = mp + ".controlPoints[" + std::to_string(i) + "]";
      if (const auto p = control_point_position(cp, where, cpp))
        add_point(out, convert_point(*p * placement.to_mm, placement.frame, Frame::LPS), where, cpp + ".position");
    }
  }
  return out;
}

std::vector<std::string_view> split_fields(std::string_view line) {
  const char sep = line.find(',') != std::string_view::npos ? ','
                   : line.find(';') != std::string_view::npos ? ';' : '\t';
  std::vector<std::string_view> out;
  std::size_t pos = 0;
  while (true) {
    const std::size_t end = line.find(sep, pos);
    out.push_back(trim(line.substr(pos, end == std::string_view::npos ? std::string_view::npos : end - pos)));
    if (end == std::string_view::npos) return out;
    pos = end + 1;
  }
}

std::string unquote(std::string_view s) {
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
  std::string out(trim(s));
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Columns of x, y, z named by a header row, and the frame those names imply; nullopt when the
// header names none of the three sets.
struct Columns {
  std::array<std::size_t, 3> index{0, 1, 2};
  Frame frame = Frame::LPS;
};
std::optional<Columns> columns_from_header(const std::vector<std::string_view>& header) {
  static const std::array<std::pair<std::array<const char*, 3>, Frame>, 3> kNames{{
      {{"x", "y", "z"}, Frame::LPS}, {{"l", "p", "s"}, Frame::LPS}, {{"r", "a", "s"}, Frame::RAS}}};
  for (const auto& entry : kNames) {
    const std::array<const char*, 3>& names = entry.first;  // a plain reference: lambdas may capture it
    Columns c;
    c.frame = entry.second;
    bool all = true;
    for (std::size_t a = 0; a < 3 && all; ++a) {
      const auto it = std::find_if(header.begin(), header.end(), [&](std::string_view h) { return unquote(h) == names[a]; });
      all = it != header.end();
      if (all) c.index[a] = static_cast<std::size_t>(it - header.begin());
    }
    if (all) return c;
  }
  return std::nullopt;
}

Eigen::Vector3d point_from_fields(const std::vector<std::string_view>& fields, const Columns& c,
                                  const std::string& where, const std::string& field) {
  Eigen::Vector3d p;
  for (std::size_t a = 0; a < 3; ++a) {
    if (c.index[a] >= fields.size())
      fail(where, field, std::to_string(fields.size()) + " fields, expected at least " + std::to_string(c.index[a] + 1));
    const auto x = parse_double(fields[c.index[a]]);
    if (!x) fail(where, field, "'" + std::string(fields[c.index[a]]).substr(0, 40) + "' is not a number");
    p[static_cast<int>(a)] = *x;
  }
  return p;
}

// One pass over the lines of a CSV or .fcsv file. `on_comment` sees each '#' line (without the
// '#'); the first other line is a header when its first field is not a number.
template <class OnComment>
std::vector<Eigen::Vector3d> read_table_points(const std::string& bytes, const std::string& where,
                                               Columns columns, bool header_allowed, OnComment on_comment) {
  std::vector<Eigen::Vector3d> out;
  std::size_t pos = 0, line_no = 0;
  bool first = true, header = false;
  while (pos < bytes.size()) {
    std::size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    const std::string_view line = trim(std::string_view(bytes).substr(pos, end - pos));
    pos = end + 1;
    ++line_no;
    if (line.empty()) continue;
    if (line.front() == '#') {
      on_comment(trim(line.substr(1)), columns, line_no);
      continue;
    }
    const auto fields = split_fields(line);
    if (first && header_allowed && !parse_double(fields[0])) {
      const auto c = columns_from_header(fields);
      if (!c) fail(where, line_field(line_no), "the header names no x,y,z (or l,p,s / r,a,s) columns");
      columns = *c;
      first = false;
      header = true;
      continue;
    }
    first = false;
    if (header_allowed && !header && fields.size() != 3)
      fail(where, line_field(line_no), std::to_string(fields.size()) + " fields, expected x,y,z (or a header row naming the columns)");
    add_point(out, convert_point(point_from_fields(fields, columns, where, line_field(line_no)), columns.frame, Frame::LPS),
              where, line_field(line_no));
  }
  return out;
}

std::vector<Eigen::Vector3d> read_csv_points(const std::string& bytes, const std::string& where) {
  return read_table_points(bytes, where, Columns{}, true, [](std::string_view, Columns&, std::size_t) {});
}

// Slicer 4's fiducial list: comments carry the frame and the column names; rows have no header.
std::vector<Eigen::Vector3d> read_fcsv_points(const std::string& bytes, const std::string& where) {
  Columns c;
  c.index = {1, 2, 3};
  c.frame = Frame::RAS;
  return read_table_points(bytes, where, c, false, [&](std::string_view text, Columns& cols, std::size_t line_no) {
    const std::size_t eq = text.find('=');
    if (eq == std::string_view::npos) return;
    const std::string key = unquote(text.substr(0, eq));
    const std::string value = unquote(text.substr(eq + 1));
    if (key == "coordinatesystem") {
      if (value == "0" || value == "ras") cols.frame = Frame::RAS;
      else if (value == "1" || value == "lps") cols.frame = Frame::LPS;
      else fail(where, "CoordinateSystem", "'" + value.substr(0, 40) + "' is not RAS (0) or LPS (1)");
    } else if (key == "columns") {
      const auto names = split_fields(text.substr(eq + 1));
      const auto found = columns_from_header(names);
      if (!found) fail(where, line_field(line_no), "the columns name no x,y,z");
      cols.index = found->index;  // the frame stays the CoordinateSystem's
    }
  });
}

}  // namespace

bool is_points_file(std::string_view path) {
  const std::string ext = file_extension(std::filesystem::path(path));
  return ext == ".mrk.json" || ext == ".csv" || ext == ".fcsv";
}

std::vector<Eigen::Vector3d> read_points(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const std::string ext = file_extension(path);
  if (!is_points_file(where)) fail(where, "extension", "'" + ext + "' is not a points file (.mrk.json .csv .fcsv)");
  const std::string bytes = read_file_bytes(path, std::min(limits.max_bytes, kMaxPointsFileBytes));
  std::vector<Eigen::Vector3d> points;
  if (ext == ".mrk.json") points = read_mrk_points(bytes, where);
  else if (ext == ".fcsv") points = read_fcsv_points(bytes, where);
  else points = read_csv_points(bytes, where);
  if (points.empty()) fail(where, ext == ".mrk.json" ? "controlPoints" : "points", "no point in the file");
  return points;
}

}  // namespace endoproto
