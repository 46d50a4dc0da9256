// Which artefact a file holds, judged from its name and, where the name is ambiguous (.vtp,
// .json), from its first bytes.
#pragma once

#include <filesystem>

namespace endoproto {

enum class ArtefactKind { Unknown, Volume, Mesh, Centreline, ChainDesign };

const char* artefact_kind_name(ArtefactKind k);

// A .vtp with polygons or strips is a Mesh, one with only lines a Centreline; a .json whose
// "format" is "endoproto-chain-design" is a ChainDesign, other .json files are Centrelines.
// Folders and globs are slice stacks or DICOM series (Volume). Reads at most 64 KiB of a file.
// `for_writing` judges by the name alone (the file may not exist yet; .vtp then means Unknown).
ArtefactKind detect_artefact_kind(const std::filesystem::path& path, bool for_writing = false);

}  // namespace endoproto
