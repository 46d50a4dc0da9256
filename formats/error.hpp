// Errors raised by readers, writers and validators of endoproto artefacts.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace endoproto {

// One-line error that names the file (or artefact) and the field at fault, so a user can act on it:
// "scan.mha: DimSize: product 1e12 exceeds the limit of 1073741824 voxels".
class FormatError : public std::runtime_error {
 public:
  FormatError(std::string_view where, std::string_view field, std::string_view what);
  const std::string& where() const { return where_; }
  const std::string& field() const { return field_; }

 private:
  std::string where_;
  std::string field_;
};

[[noreturn]] void fail(std::string_view where, std::string_view field, std::string_view what);

}  // namespace endoproto
