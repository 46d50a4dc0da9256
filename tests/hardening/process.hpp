// The hardening tests' fixtures: the programs of this build, scratch folders, inputs made once and
// shared, a small filesystem. Running the programs, with the faults injected, is
// tests/support/process.hpp. Header-only, shared by tests/hardening/test_*.cpp.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "tests/support/process.hpp"

namespace endoproto::hardening {

namespace fs = std::filesystem;
using namespace ::endoproto::testing;

// The program's path, or empty when this build does not have it (ENDOPROTO_STAGES left it out).
inline fs::path program(const std::string& stage) {
  const fs::path p = bin_dir() / ("endoproto-" + stage);
  return fs::exists(p) ? p : fs::path();
}

#define ENDOPROTO_REQUIRE_PROGRAM(var, stage)                                   \
  const ::std::filesystem::path var = ::endoproto::hardening::program(stage);   \
  if (var.empty()) GTEST_SKIP() << "endoproto-" << stage << " is not built here"

// A fresh, empty folder for one test, removed at the end (kept when the test failed, to look at).
class TempDir {
 public:
  explicit TempDir(const std::string& name) {
    path_ = fs::temp_directory_path() / ("endoproto-hardening-" + name + "-" + std::to_string(::getpid()));
    std::error_code ec;
    fs::remove_all(path_, ec);
    fs::create_directories(path_);
  }
  ~TempDir() {
    if (::testing::Test::HasFailure()) return;
    std::error_code ec;
    fs::permissions(path_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

// Every regular file under `dir` (recursively), by path relative to it, with its bytes.
inline std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = read_all(e.path());
  return out;
}

// Inputs made once in the build tree and shared by the tests, which ctest runs as separate
// processes, possibly at the same time: the first one makes them under a lock, the others wait
// and reuse them. They are made again when one of `programs` is newer.
struct Made {
  fs::path dir;
  bool ok = false;
  bool missing_program = false;  // this build lacks a program the inputs need: skip, not fail
  std::string error;
};

inline Made make_once(const std::string& name, const std::vector<std::string>& programs,
                      const std::function<std::string(const fs::path& dir)>& make) {
  Made m;
  m.dir = fs::current_path() / "hardening-work" / name;
  for (const auto& p : programs)
    if (program(p).empty()) {
      m.error = "endoproto-" + p + " is not built here";
      m.missing_program = true;
      return m;
    }
  fs::create_directories(m.dir.parent_path());
  const fs::path lock = m.dir.parent_path() / (name + ".lock");
  const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT, 0666);
  if (fd < 0 || ::flock(fd, LOCK_EX) != 0) {
    m.error = "cannot lock " + lock.string();
    return m;
  }
  const fs::path done = m.dir / ".complete";
  std::error_code ec;
  bool fresh = fs::exists(done, ec);
  for (const auto& p : programs)
    if (fresh && fs::last_write_time(program(p)) > fs::last_write_time(done)) fresh = false;
  if (!fresh) {
    fs::remove_all(m.dir, ec);
    fs::create_directories(m.dir);
    m.error = make(m.dir);
    if (m.error.empty()) std::ofstream(done) << "complete\n";
  }
  // Readable and searchable by the unprivileged user of the not-writable cases.
  for (fs::path p = m.dir; p != p.root_path() && p != fs::path(); p = p.parent_path())
    if (p.string().find("hardening-work") != std::string::npos)
      fs::permissions(p, fs::perms::others_read | fs::perms::others_exec, fs::perm_options::add, ec);
  ::flock(fd, LOCK_UN);
  ::close(fd);
  m.ok = m.error.empty();
  return m;
}

// A size-limited tmpfs mounted at `dir` for the life of the object, when this process may mount
// (root); mounted() says whether it worked.
class SmallFilesystem {
 public:
  SmallFilesystem(const fs::path& dir, std::int64_t bytes) : dir_(dir) {
    fs::create_directories(dir);
    const std::string opts = "size=" + std::to_string(bytes) + ",mode=0777";
    mounted_ = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, opts.c_str()) == 0;
  }
  ~SmallFilesystem() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  SmallFilesystem(const SmallFilesystem&) = delete;
  SmallFilesystem& operator=(const SmallFilesystem&) = delete;
  bool mounted() const { return mounted_; }

 private:
  fs::path dir_;
  bool mounted_ = false;
};

}  // namespace endoproto::hardening
