#include "formats/centreline_io/centreline_io.hpp"

#include <array>
#include <charconv>
#include <string>

#include "formats/centreline_io/centreline_codecs.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto {

namespace centreline_codec {

std::string format_double(double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), r.ptr);
}

std::string quote_text(std::string_view text) {
  std::string s;
  s += '\'';
  s.append(text.substr(0, 40));
  if (text.size() > 40) s += "...";
  s += '\'';
  return s;
}

void check_json_depth(std::string_view text, std::string_view where, int max_depth) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char ch = text[i];
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (ch == '\\')
        escaped = true;
      else if (ch == '"')
        in_string = false;
      continue;
    }
    if (ch == '"') {
      in_string = true;
    } else if (ch == '[' || ch == '{') {
      if (++depth > max_depth)
        fail(where, "JSON", "nested deeper than " + std::to_string(max_depth) + " levels at byte " + std::to_string(i));
    } else if (ch == ']' || ch == '}') {
      --depth;
    }
  }
}

}  // namespace centreline_codec

namespace {

enum class Encoding { None, Vtp, Csv, Json, Mrk };

Encoding encoding_of(const std::filesystem::path& path) {
  const std::string ext = file_extension(path);
  if (ext == ".vtp") return Encoding::Vtp;
  if (ext == ".csv") return Encoding::Csv;
  if (ext == ".mrk.json") return Encoding::Mrk;
  if (ext == ".json") return Encoding::Json;
  return Encoding::None;
}

}  // namespace

bool is_centreline_path(const std::filesystem::path& path) { return encoding_of(path) != Encoding::None; }

Centreline read_centreline(const std::filesystem::path& path, const CentrelineReadOptions& options) {
  namespace codec = centreline_codec;
  Centreline c;
  switch (encoding_of(path)) {
    case Encoding::Vtp: c = codec::read_vtp(path, options); break;
    case Encoding::Csv: c = codec::read_csv(path, options); break;
    case Encoding::Json: c = codec::read_json(path, options); break;
    case Encoding::Mrk: c = codec::read_mrk(path, options); break;
    case Encoding::None:
      fail(path.string(), "extension",
           centreline_codec::quote_text(file_extension(path)) + " is not a centreline encoding (.vtp .csv .json .mrk.json)");
  }
  if (c.branches.empty()) fail(path.string(), "branches", "none: the file holds no centreline");
  validate_centreline(c, path.string());
  return c;
}

void write_centreline(const std::filesystem::path& path, const Centreline& c, const CentrelineWriteOptions& options) {
  namespace codec = centreline_codec;
  const Encoding e = encoding_of(path);
  if (e == Encoding::None)
    fail(path.string(), "extension",
         centreline_codec::quote_text(file_extension(path)) + " is not a centreline encoding (.vtp .csv .json .mrk.json)");
  // Never write what our own readers would refuse.
  if (c.branches.empty()) fail(path.string(), "branches", "none: an empty centreline is not written");
  validate_centreline(c, path.string());
  Centreline out = c;
  convert_centreline_frame(out, options.file_frame != Frame::LPS);
  switch (e) {
    case Encoding::Vtp: codec::write_vtp(path, out, options.file_frame); break;
    case Encoding::Csv: codec::write_csv(path, out, options.file_frame); break;
    case Encoding::Json: codec::write_json(path, out, options.file_frame); break;
    case Encoding::Mrk: codec::write_mrk(path, out, options.file_frame); break;
    case Encoding::None: break;
  }
}

}  // namespace endoproto
