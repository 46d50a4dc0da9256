// Debian's GDCM is built with assertions enabled, and truncated or corrupt files trip them: the
// process aborts instead of getting an error code. The DICOM readers put every file through the
// GDCM calls they make in a forked child first. Internal to the DICOM readers.
#pragma once

#include <filesystem>
#include <vector>

#include "formats/limits.hpp"

namespace endoproto::dicom {

enum class GdcmCheck {
  Headers,  // the header read up to the pixel data (the header pass over every file of a folder)
  Pixels,   // that, then the image read and its decode (only the files to be decoded, once the
            // readers have checked their headers against the limits)
};

// Runs GDCM's calls of `what` on each file in a forked child; a file on which the child dies (or
// hangs for 120 s) becomes a FormatError naming it. Failures GDCM reports are left to the real
// pass, which runs only on files GDCM survives. Decodes larger than `limits` are not tried.
void check_gdcm_survives(const std::vector<std::filesystem::path>& files, const ReadLimits& limits, GdcmCheck what);

}  // namespace endoproto::dicom
