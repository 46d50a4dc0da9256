#include "formats/trajectory_io.hpp"

#include <charconv>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto {

namespace {

constexpr std::string_view kMagic = "# endoproto-chain-trajectory v1";

std::string column_name(int col, int links) {
  if (col == 0) return "time_s";
  if (col == 1) return "insertion_mm";
  if (col < 2 + links) return "theta_" + std::to_string(col - 1) + "_deg";
  return "force_" + std::to_string(col - 1 - links) + "_N";
}

// A moving duct's columns, after the forces (ChainTrajectory::wall_offset_mm, wall_radius_scale).
constexpr std::string_view kWallColumns[4] = {"wall_dx_mm", "wall_dy_mm", "wall_dz_mm", "wall_radius_scale"};

void put(std::string& out, double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.17g", v);
  out.append(buf, static_cast<std::size_t>(n));
}

// Splits the next line off `text` (without its '\n' or '\r\n').
bool next_line(std::string_view& text, std::string_view& line) {
  if (text.empty()) return false;
  const std::size_t nl = text.find('\n');
  line = text.substr(0, nl);
  text = nl == std::string_view::npos ? std::string_view() : text.substr(nl + 1);
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return true;
}

}  // namespace

void write_trajectory_csv(const std::filesystem::path& path, const ChainTrajectory& t) {
  const std::string where = path.string();
  validate_trajectory(t, where);
  const int N = t.links;
  std::string out(kMagic);
  out += '\n';
  for (int c = 0; c < 2 + 2 * N; ++c) {
    if (c) out += ',';
    out += column_name(c, N);
  }
  const bool wall = t.moving_wall();
  if (wall)
    for (std::string_view w : kWallColumns) {
      out += ',';
      out += w;
    }
  out += '\n';
  for (std::size_t i = 0; i < t.samples(); ++i) {
    put(out, t.time_s[i]);
    out += ',';
    put(out, t.insertion_mm[i]);
    for (int j = 1; j <= N; ++j) { out += ','; put(out, t.angle_deg(i, j)); }
    for (int j = 1; j <= N; ++j) { out += ','; put(out, t.force_N(i, j)); }
    if (wall) {
      for (int a = 0; a < 3; ++a) { out += ','; put(out, t.wall_offset_mm[3 * i + static_cast<std::size_t>(a)]); }
      out += ',';
      put(out, t.wall_radius_scale[i]);
    }
    out += '\n';
  }
  write_file_atomic(path, out);
}

ChainTrajectory read_trajectory_csv(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const std::string bytes = read_file_bytes(path, limits.max_bytes);
  std::string_view text = bytes, line;
  if (!next_line(text, line) || line != kMagic)
    fail(where, "header", "expected the first line \"" + std::string(kMagic) + "\"");
  if (!next_line(text, line)) fail(where, "header", "missing the column names");
  // Columns: time_s, insertion_mm, then N angles and N forces (and the wall's four).
  std::vector<std::string_view> names;
  for (std::size_t start = 0;;) {
    const std::size_t comma = line.find(',', start);
    names.push_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  // A moving duct's four columns close the row.
  const bool wall = names.size() >= 8 && names[names.size() - 4] == kWallColumns[0];
  if (wall)
    for (std::size_t w = 0; w < 4; ++w)
      if (names[names.size() - 4 + w] != kWallColumns[w])
        fail(where, "header", "column " + std::to_string(names.size() - 3 + w) + " must be " + std::string(kWallColumns[w]));
  const std::size_t chain_cols = names.size() - (wall ? 4 : 0);
  if (chain_cols < 4 || chain_cols % 2 != 0)
    fail(where, "header", "expected 2 + 2 N columns, got " + std::to_string(names.size()));
  ChainTrajectory t;
  t.links = static_cast<int>((chain_cols - 2) / 2);
  for (int c = 0; c < static_cast<int>(chain_cols); ++c)
    if (names[static_cast<std::size_t>(c)] != column_name(c, t.links))
      fail(where, "header", "column " + std::to_string(c + 1) + " must be " + column_name(c, t.links) +
                                " (got \"" + std::string(names[static_cast<std::size_t>(c)]) + "\")");
  // Every row holds at least 2 + 2 N bytes of numbers and commas: bound the rows before reserving.
  const std::size_t cols = names.size();
  const std::size_t max_rows = text.size() / (2 * cols) + 1;
  if (static_cast<double>(max_rows) * static_cast<double>(cols) > static_cast<double>(limits.max_elements))
    fail(where, "rows", "value count exceeds the limit of " + std::to_string(limits.max_elements));
  std::vector<double> row(cols);
  std::size_t row_index = 0;
  while (next_line(text, line)) {
    if (line.empty()) continue;
    ++row_index;
    std::size_t start = 0;
    for (std::size_t c = 0; c < cols; ++c) {
      const std::size_t comma = line.find(',', start);
      const bool last = c + 1 == cols;
      if ((comma == std::string_view::npos) != last)
        fail(where, "row " + std::to_string(row_index),
             "expected " + std::to_string(cols) + " values");
      const std::string_view cell = line.substr(start, last ? std::string_view::npos : comma - start);
      const char* b = cell.data();
      const char* e = b + cell.size();
      const auto r = std::from_chars(b, e, row[c]);
      if (r.ec != std::errc() || r.ptr != e || cell.empty())
        fail(where, "row " + std::to_string(row_index) + ", " +
                        (c < chain_cols ? column_name(static_cast<int>(c), t.links) : std::string(kWallColumns[c - chain_cols])),
             "expected a number (got \"" + std::string(cell) + "\")");
      start = comma + 1;
    }
    t.append(row[0], row[1], row.data() + 2, row.data() + 2 + t.links);
    if (wall) t.append_wall(row.data() + chain_cols, row[chain_cols + 3]);
  }
  validate_trajectory(t, where);
  return t;
}

}  // namespace endoproto
