// The byte layout of a DICOM file, walked independently of GDCM before GDCM sees the file: GDCM
// allocates (and zero-fills) whatever length a data element declares before it finds the file
// too short, and it reads a file cut inside its pixel data as complete. So every element's
// declared length, nested sequences and items included, is checked against the bytes present.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace endoproto {

struct DicomLayoutFault {
  std::string field;    // "PixelData", or "element (gggg,eeee)"
  std::string message;  // what is wrong, with the byte offset
};

// The first element whose declared length runs past the end of the file or of its enclosing
// item or sequence, or whose header cannot be read (an explicit VR that is no VR, nesting deeper
// than any real file): nullopt when the layout is sound, and also for a deflated data set, whose
// layout is only known once inflated. Files with and without the 128-byte preamble and "DICM"
// are walked; the data set's encoding (implicit or explicit VR, little or big endian) comes from
// the file meta group's TransferSyntaxUID, as GDCM takes it.
std::optional<DicomLayoutFault> dicom_layout_fault(const std::filesystem::path& path);

// True when the file has the 128-byte preamble followed by "DICM" (Part 10 files).
bool has_dicm_magic(const std::filesystem::path& path);

}  // namespace endoproto
