// Debian's GDCM is built with assertions enabled, and truncated or corrupt files trip them: the
// process aborts instead of getting an error code. The DICOM readers put every file through the
// GDCM calls they make in a forked child first. Internal to the DICOM readers.
#pragma once

#include <filesystem>
#include <vector>

#include "formats/limits.hpp"

namespace endoproto::dicom {

// Runs GDCM's header read and, for images within `limits`, the pixel decode of each file in a
// forked child; a file on which the child dies (or hangs for 120 s) becomes a FormatError naming
// it. Failures GDCM reports are left to the real pass, which runs only on files GDCM survives.
void check_gdcm_survives(const std::vector<std::filesystem::path>& files, const ReadLimits& limits);

}  // namespace endoproto::dicom
