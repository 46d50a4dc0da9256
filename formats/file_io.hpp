// Whole-file reads with a size bound and crash-safe writes (temporary name, then rename).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>

namespace endoproto {

// Reads the whole file. Throws FormatError naming the file when it cannot be opened, is not a
// regular file, or is larger than max_bytes.
std::string read_file_bytes(const std::filesystem::path& path, std::int64_t max_bytes);

// Writes bytes to `path` atomically: they go to a temporary file in the same folder, are flushed
// and fsync'ed, then renamed over `path`. On any failure the temporary is removed, the previous
// content of `path` (if any) is untouched, and FormatError names the file.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

// Same, for writers that stream: `produce` receives the temporary path to write to.
void write_file_atomic_with(const std::filesystem::path& path,
                            const std::function<void(const std::filesystem::path& tmp)>& produce);

// Lower-case extension of a file name, with compound endings kept whole: "a.nii.gz" -> ".nii.gz",
// "b.mrk.json" -> ".mrk.json", "c.STL" -> ".stl".
std::string file_extension(const std::filesystem::path& path);

}  // namespace endoproto
