// A minimal XML reader for the subset VTK XML files use: elements, attributes, character data,
// comments, processing instructions, and the <AppendedData> section whose bytes after '_' are
// opaque (raw binary may contain any byte, so parsing stops there).
//
// No DTDs, no namespaces, no CDATA sections (VTK writes none); entities are decoded in attribute
// values only (character data of VTK files is numbers or base64).
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace endoproto::vtk {

struct XmlElement {
  std::string_view name;
  std::vector<std::pair<std::string_view, std::string>> attributes;
  // Character data directly inside the element, in pieces split by child elements (VTK puts an
  // <InformationKey> child inside a DataArray after its data).
  std::vector<std::string_view> text;
  std::vector<std::size_t> children;  // indices into XmlDocument::elements
  std::size_t line = 0;               // 1-based line of the start tag, for error messages

  const std::string* attribute(std::string_view key) const;
};

struct XmlDocument {
  std::vector<XmlElement> elements;  // elements[0] is the root
  // Offset in the source of the byte after the '_' that opens <AppendedData>; the section then
  // runs to the end of the source.
  std::optional<std::size_t> appended_offset;

  const XmlElement& root() const { return elements.front(); }
  // Children of `e` named `name`, in document order.
  std::vector<const XmlElement*> children(const XmlElement& e, std::string_view name) const;
  const XmlElement* child(const XmlElement& e, std::string_view name) const;
};

// Parses `source` (which must outlive the document: names and text are views into it). Throws
// FormatError(where, "XML", "line N: ...") on malformed markup or nesting deeper than max_depth.
XmlDocument parse_xml(std::string_view source, std::string_view where, std::size_t max_depth = 64);

}  // namespace endoproto::vtk
