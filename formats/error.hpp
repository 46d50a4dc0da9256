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
  FormatError(std::string_view where, std::string_view field, std::string_view what, std::string detail = {});
  const std::string& where() const { return where_; }
  const std::string& field() const { return field_; }
  // Lines a program prints after the one-line message, each ending in '\n' (what to choose from,
  // such as the series of a DICOM folder); empty for most errors. Not part of what().
  const std::string& detail() const { return detail_; }

 private:
  std::string where_;
  std::string field_;
  std::string detail_;
};

[[noreturn]] void fail(std::string_view where, std::string_view field, std::string_view what);

}  // namespace endoproto
