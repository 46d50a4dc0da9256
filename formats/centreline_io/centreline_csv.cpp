// Centreline as CSV: one row per point, branches numbered 0..B-1 in file order.
//
//   # endoproto centreline, frame: LPS, units: mm
//   branch,index,x_mm,y_mm,z_mm,radius_mm,arc_mm,tx,ty,tz
//   0,0,12.5,-3,40,4.1,0,0,0,1
//
// The reader finds columns by name (any order, extra columns ignored). branch, index, x_mm,
// y_mm, z_mm and radius_mm are required; arc_mm and tx,ty,tz are taken as stored when present
// and recomputed otherwise. The graph nodes are not stored: they are rebuilt with build_nodes.
// A "frame:" in a comment before the column header gives the frame, else options.file_frame.
#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formats/centreline_io/centreline_codecs.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto::centreline_codec {

namespace {

constexpr std::array<const char*, 10> kColumns = {"branch", "index", "x_mm", "y_mm", "z_mm",
                                                  "radius_mm", "arc_mm", "tx", "ty", "tz"};
enum Column { kBranch, kIndex, kX, kY, kZ, kRadius, kArc, kTx, kTy, kTz, kColumnCount };
constexpr int kRequiredColumns = kRadius + 1;  // branch .. radius_mm

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string line_field(std::size_t line, const char* column) {
  return "line " + std::to_string(line) + ": " + column;
}

double parse_number(std::string_view text, std::string_view where, std::size_t line, const char* column) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  double v = 0.0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || r.ec == std::errc::invalid_argument || r.ptr != text.data() + text.size())
    fail(where, line_field(line, column), "not a number: " + quote_text(text));
  if (r.ec == std::errc::result_out_of_range || !std::isfinite(v))
    fail(where, line_field(line, column), "not a finite number: " + quote_text(text));
  return v;
}

std::int64_t parse_count(std::string_view text, std::string_view where, std::size_t line, const char* column) {
  std::int64_t v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size() || v < 0)
    fail(where, line_field(line, column), "not a non-negative integer: " + quote_text(text));
  return v;
}

// "frame: RAS" anywhere in a comment line; nullopt when the comment names no frame.
std::optional<Frame> frame_in_comment(std::string_view comment, std::string_view where, std::size_t line) {
  const auto at = comment.find("frame:");
  if (at == std::string_view::npos) return std::nullopt;
  std::string_view rest = trim(comment.substr(at + 6));
  std::size_t n = 0;
  while (n < rest.size() && std::isalpha(static_cast<unsigned char>(rest[n]))) ++n;
  const auto f = parse_frame(rest.substr(0, n));
  if (!f) fail(where, "line " + std::to_string(line) + ": frame", "unknown frame " + quote_text(rest.substr(0, n)) + ", expected LPS or RAS");
  return f;
}

// Refuses a comment that declares units other than millimetres.
void check_units_in_comment(std::string_view comment, std::string_view where, std::size_t line) {
  const auto at = comment.find("units:");
  if (at == std::string_view::npos) return;
  std::string_view rest = trim(comment.substr(at + 6));
  std::size_t n = 0;
  while (n < rest.size() && std::isalpha(static_cast<unsigned char>(rest[n]))) ++n;
  if (rest.substr(0, n) != "mm")
    fail(where, "line " + std::to_string(line) + ": units", quote_text(rest.substr(0, n)) + ", expected mm");
}

}  // namespace

Centreline read_csv(const std::filesystem::path& path, const CentrelineReadOptions& options) {
  const std::string where = path.string();
  const std::string bytes = read_file_bytes(path, options.limits.max_bytes);
  const std::string_view text(bytes);

  Frame frame = options.file_frame;
  std::array<int, kColumnCount> col;
  col.fill(-1);
  std::size_t header_fields = 0;
  bool have_header = false, have_arc = false, have_tangent = false;
  std::int64_t points = 0;
  Centreline c;

  std::size_t line_no = 0, pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view line = trim(text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos));
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (line.empty()) continue;
    if (line.front() == '#') {
      if (!have_header) {
        if (auto f = frame_in_comment(line, where, line_no)) frame = *f;
        check_units_in_comment(line, where, line_no);
      }
      continue;
    }
    const auto fields = split_commas(line);
    if (!have_header) {
      have_header = true;
      header_fields = fields.size();
      for (std::size_t i = 0; i < fields.size(); ++i)
        for (int k = 0; k < kColumnCount; ++k)
          if (fields[i] == kColumns[k]) {
            if (col[k] >= 0) fail(where, line_field(line_no, kColumns[k]), "column given twice");
            col[k] = static_cast<int>(i);
          }
      for (int k = 0; k < kRequiredColumns; ++k)
        if (col[k] < 0)
          fail(where, kColumns[k], "missing column (header on line " + std::to_string(line_no) + ")");
      have_arc = col[kArc] >= 0;
      have_tangent = col[kTx] >= 0 && col[kTy] >= 0 && col[kTz] >= 0;
      continue;
    }
    if (fields.size() != header_fields)
      fail(where, "line " + std::to_string(line_no),
           std::to_string(fields.size()) + " fields, the header has " + std::to_string(header_fields));
    if (++points > options.limits.max_elements)
      fail(where, "line " + std::to_string(line_no),
           "more than the limit of " + std::to_string(options.limits.max_elements) + " points");

    const std::int64_t branch = parse_count(fields[col[kBranch]], where, line_no, "branch");
    const std::int64_t index = parse_count(fields[col[kIndex]], where, line_no, "index");
    const auto nb = static_cast<std::int64_t>(c.branches.size());
    if (branch == nb) {
      c.branches.emplace_back();
    } else if (branch != nb - 1) {
      fail(where, line_field(line_no, "branch"),
           std::to_string(branch) + " out of sequence: expected " +
               (nb == 0 ? std::string("0") : std::to_string(nb - 1) + " or " + std::to_string(nb)) +
               " (branches are numbered 0..B-1 in file order)");
    }
    auto& pts = c.branches.back().points;
    if (index != static_cast<std::int64_t>(pts.size()))
      fail(where, line_field(line_no, "index"),
           std::to_string(index) + " out of sequence: expected " + std::to_string(pts.size()));

    CentrelinePoint p;
    p.position_mm = {parse_number(fields[col[kX]], where, line_no, "x_mm"),
                     parse_number(fields[col[kY]], where, line_no, "y_mm"),
                     parse_number(fields[col[kZ]], where, line_no, "z_mm")};
    p.radius_mm = parse_number(fields[col[kRadius]], where, line_no, "radius_mm");
    if (p.radius_mm < 0.0) fail(where, line_field(line_no, "radius_mm"), "negative");
    if (have_arc) p.arc_mm = parse_number(fields[col[kArc]], where, line_no, "arc_mm");
    if (have_tangent)
      p.tangent = {parse_number(fields[col[kTx]], where, line_no, "tx"),
                   parse_number(fields[col[kTy]], where, line_no, "ty"),
                   parse_number(fields[col[kTz]], where, line_no, "tz")};
    pts.push_back(p);
  }
  if (!have_header) fail(where, "header", "missing: expected a line " + std::string("branch,index,x_mm,..."));
  for (std::size_t b = 0; b < c.branches.size(); ++b)
    if (c.branches[b].points.size() < 2)
      fail(where, "branch " + std::to_string(b), "has " + std::to_string(c.branches[b].points.size()) +
                                                     " point, a branch needs at least 2");

  convert_centreline_frame(c, frame != Frame::LPS);
  const Centreline stored = c;
  build_nodes(c);
  // build_nodes recomputed arcs and tangents; the file's own values win when it has them and no
  // branch had to be turned around (turned, the stored values would run the wrong way).
  bool same_orientation = true;
  for (std::size_t b = 0; b < c.branches.size(); ++b)
    same_orientation = same_orientation &&
                       c.branches[b].points.front().position_mm == stored.branches[b].points.front().position_mm;
  if (same_orientation && (have_arc || have_tangent))
    for (std::size_t b = 0; b < c.branches.size(); ++b)
      for (std::size_t i = 0; i < c.branches[b].points.size(); ++i) {
        if (have_arc) c.branches[b].points[i].arc_mm = stored.branches[b].points[i].arc_mm;
        if (have_tangent) c.branches[b].points[i].tangent = stored.branches[b].points[i].tangent;
      }
  return c;
}

void write_csv(const std::filesystem::path& path, const Centreline& c, Frame file_frame) {
  std::string out;
  out.reserve(c.point_count() * 160 + 128);
  out += "# endoproto centreline, frame: ";
  out += frame_name(file_frame);
  out += ", units: mm\n";
  for (std::size_t k = 0; k < kColumns.size(); ++k) {
    if (k) out += ',';
    out += kColumns[k];
  }
  out += '\n';
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const auto& pts = c.branches[b].points;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const auto& p = pts[i];
      out += std::to_string(b);
      out += ',';
      out += std::to_string(i);
      for (double v : {p.position_mm.x(), p.position_mm.y(), p.position_mm.z(), p.radius_mm, p.arc_mm,
                       p.tangent.x(), p.tangent.y(), p.tangent.z()}) {
        out += ',';
        out += format_double(v);
      }
      out += '\n';
    }
  }
  write_file_atomic(path, out);
}

}  // namespace endoproto::centreline_codec
