#include "formats/error.hpp"

namespace endoproto {

// An error is one line: a message may quote the input or a library's multi-line text, so control
// characters are escaped and trailing white space dropped.
static void append_one_line(std::string& s, std::string_view text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' ' || text.back() == '\t'))
    text.remove_suffix(1);
  static const char* hex = "0123456789abcdef";
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n') s += "\\n";
    else if (c == '\r') s += "\\r";
    else if (c == '\t') s += "\\t";
    else if (u < 0x20 || u == 0x7f) {
      s += "\\x";
      s += hex[u >> 4];
      s += hex[u & 15];
    } else s += c;
  }
}

static std::string compose(std::string_view where, std::string_view field, std::string_view what) {
  std::string s;
  append_one_line(s, where);
  if (!field.empty()) {
    s += ": ";
    append_one_line(s, field);
  }
  s += ": ";
  append_one_line(s, what);
  return s;
}

FormatError::FormatError(std::string_view where, std::string_view field, std::string_view what, std::string detail)
    : std::runtime_error(compose(where, field, what)), where_(where), field_(field), detail_(std::move(detail)) {}

void fail(std::string_view where, std::string_view field, std::string_view what) {
  throw FormatError(where, field, what);
}

}  // namespace endoproto
