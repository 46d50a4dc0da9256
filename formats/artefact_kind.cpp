#include "formats/artefact_kind.hpp"

#include <fstream>
#include <regex>
#include <string>

#include "formats/file_io.hpp"

namespace endoproto {

const char* artefact_kind_name(ArtefactKind k) {
  switch (k) {
    case ArtefactKind::Volume: return "volume";
    case ArtefactKind::Mesh: return "mesh";
    case ArtefactKind::Centreline: return "centreline";
    case ArtefactKind::ChainDesign: return "chain design";
    case ArtefactKind::Unknown: break;
  }
  return "unknown";
}

static std::string head_of(const std::filesystem::path& path, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string s(n, '\0');
  in.read(s.data(), static_cast<std::streamsize>(n));
  s.resize(static_cast<std::size_t>(in.gcount()));
  return s;
}

static long long attribute_count(const std::string& text, const char* name) {
  const std::regex re(std::string(name) + "\\s*=\\s*\"(\\d+)\"");
  long long total = 0;
  for (std::sregex_iterator it(text.begin(), text.end(), re), end; it != end; ++it)
    total += std::stoll((*it)[1].str());
  return total;
}

ArtefactKind detect_artefact_kind(const std::filesystem::path& path, bool for_writing) {
  const std::string name = path.filename().string();
  if (!for_writing && (std::filesystem::is_directory(path) ||
                       name.find_first_of("*?") != std::string::npos))
    return ArtefactKind::Volume;
  const std::string ext = file_extension(path);
  if (ext == ".mha" || ext == ".mhd" || ext == ".nii" || ext == ".nii.gz" || ext == ".nrrd" ||
      ext == ".nhdr" || (ext == ".dcm" && !for_writing))
    return ArtefactKind::Volume;
  if (ext == ".stl" || ext == ".ply" || ext == ".obj" || ext == ".vtk") return ArtefactKind::Mesh;
  if (ext == ".csv" || ext == ".mrk.json") return ArtefactKind::Centreline;
  if (for_writing) return ext == ".json" ? ArtefactKind::Centreline : ArtefactKind::Unknown;
  if (ext == ".json") {
    const std::string head = head_of(path, 4096);
    return head.find("\"endoproto-chain-design\"") != std::string::npos ? ArtefactKind::ChainDesign
                                                                          : ArtefactKind::Centreline;
  }
  if (ext == ".vtp") {
    const std::string head = head_of(path, 65536);
    if (attribute_count(head, "NumberOfPolys") + attribute_count(head, "NumberOfStrips") > 0)
      return ArtefactKind::Mesh;
    if (attribute_count(head, "NumberOfLines") > 0) return ArtefactKind::Centreline;
    return ArtefactKind::Unknown;
  }
  return ArtefactKind::Unknown;
}

}  // namespace endoproto
