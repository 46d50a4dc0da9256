// endoproto-convert: any volume, mesh or centreline encoding to another, chosen by extension.
#pragma once

#include <filesystem>
#include <string>

#include "formats/artefact_kind.hpp"
#include "formats/frame.hpp"

namespace endoproto {

struct ConvertOptions {
  // Frame of point coordinates in inputs that carry no frame tag (.vtp, .stl, .ply, .obj).
  Frame input_frame = Frame::LPS;
  // Frame of point coordinates written to mesh and centreline outputs. Volume files always carry
  // their own geometry (MetaImage/NRRD in LPS, NIfTI in RAS as its standard demands).
  Frame output_frame = Frame::LPS;
  // DICOM input holding several series: the one to read (VolumeReadOptions::dicom_series).
  std::string dicom_series;
};

struct ConvertResult {
  ArtefactKind kind = ArtefactKind::Unknown;
  std::string summary;  // one line: what was read and written
};

// Reads `input`, writes `output` (atomically). Throws FormatError (naming the file) when the
// input cannot be read, or the output extension cannot hold the input's kind of artefact.
ConvertResult convert_file(const std::filesystem::path& input, const std::filesystem::path& output,
                           const ConvertOptions& options = {});

}  // namespace endoproto
