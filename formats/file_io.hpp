// Whole-file reads with a size bound and crash-safe writes (temporary name, then rename).
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace endoproto {

// Reads the whole file. Throws FormatError naming the file when it cannot be opened, is not a
// regular file, or is larger than max_bytes.
std::string read_file_bytes(const std::filesystem::path& path, std::int64_t max_bytes);

// The first `head_bytes` bytes of a file (all of it when it is shorter) and its size, with the
// checks of read_file_bytes: a reader parses a header before it knows where the data lies.
struct FileHead {
  std::string bytes;
  std::int64_t file_size = 0;
  bool whole() const { return static_cast<std::int64_t>(bytes.size()) == file_size; }
};
FileHead read_file_head(const std::filesystem::path& path, std::int64_t head_bytes, std::int64_t max_bytes);

// Reads exactly `count` bytes at `offset` into `dst` (a volume's own storage, say); FormatError
// naming the file when it cannot, for example when the file was cut short since its size was read.
void read_file_range(const std::filesystem::path& path, std::int64_t offset, void* dst, std::int64_t count);

// Writes bytes to `path` atomically: they go to a temporary file in the same folder, are flushed
// and fsync'ed, then renamed over `path`. On any failure the temporary is removed, the previous
// content of `path` (if any) is untouched, and FormatError names the file.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

// Same, for content in several pieces (a header, then voxels that stay where they are): the
// pieces are written one after the other, never concatenated in memory.
void write_file_atomic(const std::filesystem::path& path, std::initializer_list<std::string_view> parts);

// Same, for writers that stream: `produce` receives the temporary path to write to.
void write_file_atomic_with(const std::filesystem::path& path,
                            const std::function<void(const std::filesystem::path& tmp)>& produce);

// Writes files that belong together (a run's outputs) so that all of them appear or none: each is
// written to a temporary beside it, and only once every one was written are they renamed into
// place, fsync'ed first. Should a writer or a rename fail, the temporaries are removed and so are
// the files of the set already renamed; a set destroyed without commit() leaves nothing either.
class AtomicFileSet {
 public:
  AtomicFileSet() = default;
  ~AtomicFileSet();
  AtomicFileSet(const AtomicFileSet&) = delete;
  AtomicFileSet& operator=(const AtomicFileSet&) = delete;

  // Runs `produce` on the temporary of `path`: "out.nii.gz" -> "out.tmp.<pid>.<n>.nii.gz" in the
  // same folder (writers pick the encoding from the extension; the same folder makes the rename
  // atomic). An error names `path`, the one the user gave, not the temporary.
  void write(const std::filesystem::path& path, const std::function<void(const std::filesystem::path& tmp)>& produce);

  // Renames every temporary into place. Throws FormatError naming the file that could not be.
  void commit();

 private:
  void discard() noexcept;
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> pending_;  // (temporary, final)
};

// Lower-case extension of a file name, with compound endings kept whole: "a.nii.gz" -> ".nii.gz",
// "b.mrk.json" -> ".mrk.json", "c.STL" -> ".stl".
std::string file_extension(const std::filesystem::path& path);

}  // namespace endoproto
