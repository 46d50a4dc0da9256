#include "formats/error.hpp"

namespace endoproto {

static std::string compose(std::string_view where, std::string_view field, std::string_view what) {
  std::string s(where);
  if (!field.empty()) {
    s += ": ";
    s += field;
  }
  s += ": ";
  s += what;
  return s;
}

FormatError::FormatError(std::string_view where, std::string_view field, std::string_view what)
    : std::runtime_error(compose(where, field, what)), where_(where), field_(field) {}

void fail(std::string_view where, std::string_view field, std::string_view what) {
  throw FormatError(where, field, what);
}

}  // namespace endoproto
