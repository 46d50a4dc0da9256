#include "formats/file_io.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "formats/error.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

// The size of a regular file no larger than max_bytes.
std::int64_t checked_file_size(const fs::path& path, std::int64_t max_bytes) {
  const std::string where = path.string();
  std::error_code ec;
  const auto status = fs::status(path, ec);
  if (ec || !fs::exists(status)) fail(where, "", "no such file");
  if (!fs::is_regular_file(status)) fail(where, "", "not a regular file");
  const auto size = fs::file_size(path, ec);
  if (ec) fail(where, "", "cannot read its size");
  if (static_cast<std::int64_t>(size) > max_bytes)
    fail(where, "", "file of " + std::to_string(size) + " bytes exceeds the limit of " +
                        std::to_string(max_bytes) + " bytes");
  return static_cast<std::int64_t>(size);
}

}  // namespace

void read_file_range(const fs::path& path, std::int64_t offset, void* dst, std::int64_t count) {
  const std::string where = path.string();
  if (count <= 0) return;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(where, "", std::string("cannot open: ") + std::strerror(errno));
  char* out = static_cast<char*>(dst);
  std::int64_t done = 0;
  while (done < count) {
    const size_t chunk = static_cast<size_t>(std::min<std::int64_t>(count - done, std::int64_t{1} << 30));
    const ssize_t n = ::pread(fd, out + done, chunk, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : 0;
      ::close(fd);
      fail(where, "", err ? std::string("read failed: ") + std::strerror(err)
                          : "short read: the file ended after " + std::to_string(offset + done) + " bytes");
    }
    done += n;
  }
  ::close(fd);
}

FileHead read_file_head(const fs::path& path, std::int64_t head_bytes, std::int64_t max_bytes) {
  FileHead head;
  head.file_size = checked_file_size(path, max_bytes);
  head.bytes.resize(static_cast<size_t>(std::clamp<std::int64_t>(head_bytes, 0, head.file_size)));
  read_file_range(path, 0, head.bytes.data(), static_cast<std::int64_t>(head.bytes.size()));
  return head;
}

std::string read_file_bytes(const fs::path& path, std::int64_t max_bytes) {
  return read_file_head(path, std::numeric_limits<std::int64_t>::max(), max_bytes).bytes;
}

static std::atomic<unsigned> temporary_counter{0};

static fs::path temporary_beside(const fs::path& path) {
  fs::path tmp = path;
  tmp += ".tmp." + std::to_string(::getpid()) + "." + std::to_string(temporary_counter++);
  return tmp;
}

static void fsync_file(const fs::path& p, const std::string& where) {
  const int fd = ::open(p.c_str(), O_RDONLY);
  if (fd < 0) fail(where, "", std::string("cannot reopen temporary: ") + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) fail(where, "", std::string("fsync failed: ") + std::strerror(err));
}

void write_file_atomic_with(const fs::path& path,
                            const std::function<void(const fs::path& tmp)>& produce) {
  const std::string where = path.string();
  const fs::path tmp = temporary_beside(path);
  try {
    produce(tmp);
    fsync_file(tmp, where);
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) fail(where, "", "cannot rename temporary into place: " + ec.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

void write_file_atomic(const fs::path& path, std::initializer_list<std::string_view> parts) {
  write_file_atomic_with(path, [&](const fs::path& tmp) {
    const std::string where = path.string();
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) fail(where, "", std::string("cannot create: ") + std::strerror(errno));
    bool ok = true;
    int err = 0;
    for (const std::string_view bytes : parts) {
      if (bytes.empty()) continue;
      ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
      if (!ok) {
        err = errno;
        break;
      }
    }
    if (ok && std::fflush(f) != 0) {
      ok = false;
      err = errno;
    }
    if (std::fclose(f) != 0 && ok) {
      ok = false;
      err = errno;
    }
    if (!ok) fail(where, "", std::string("write failed: ") + std::strerror(err ? err : EIO));
  });
}

void write_file_atomic(const fs::path& path, std::string_view bytes) { write_file_atomic(path, {bytes}); }

AtomicFileSet::~AtomicFileSet() { discard(); }

void AtomicFileSet::discard() noexcept {
  for (const auto& [tmp, final_path] : pending_) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
  }
  pending_.clear();
}

void AtomicFileSet::write(const fs::path& path, const std::function<void(const fs::path& tmp)>& produce) {
  const std::string name = path.filename().string();
  const std::string ext = file_extension(path);
  const fs::path tmp = path.parent_path() / (name.substr(0, name.size() - ext.size()) + ".tmp." +
                                             std::to_string(::getpid()) + "." +
                                             std::to_string(temporary_counter++) + ext);
  pending_.emplace_back(tmp, path);
  try {
    produce(tmp);
  } catch (const std::exception& e) {
    std::string what = e.what();
    const std::string t = tmp.string(), f = path.string();
    for (size_t at = what.find(t); at != std::string::npos; at = what.find(t, at + f.size())) what.replace(at, t.size(), f);
    throw std::runtime_error(what);
  }
}

void AtomicFileSet::commit() {
  for (const auto& [tmp, final_path] : pending_) fsync_file(tmp, final_path.string());
  std::vector<fs::path> renamed;
  for (const auto& [tmp, final_path] : pending_) {
    std::error_code ec;
    fs::rename(tmp, final_path, ec);
    if (ec) {
      // A partial set of outputs would pass for a complete one.
      for (const auto& r : renamed) fs::remove(r, ec);
      fail(final_path.string(), "rename", ec.message());
    }
    renamed.push_back(final_path);
  }
  pending_.clear();
}

std::string file_extension(const fs::path& path) {
  std::string name = path.filename().string();
  std::transform(name.begin(), name.end(), name.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* compound : {".nii.gz", ".mrk.json", ".tar.gz"}) {
    const std::string c(compound);
    if (name.size() > c.size() && name.compare(name.size() - c.size(), c.size(), c) == 0) return c;
  }
  const auto dot = name.rfind('.');
  if (dot == std::string::npos || dot == 0) return {};
  return name.substr(dot);
}

}  // namespace endoproto
