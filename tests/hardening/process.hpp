// Runs the endoproto programs as a user would, in a child process, with the faults the hardening
// tests inject: a file-size limit, another user's rights, a memory limit, a SIGKILL at a chosen
// moment. Header-only, shared by tests/hardening/test_*.cpp.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace endoproto::hardening {

namespace fs = std::filesystem;

inline fs::path bin_dir() { return ENDOPROTO_BIN_DIR; }

// The program's path, or empty when this build does not have it (ENDOPROTO_STAGES left it out).
inline fs::path program(const std::string& stage) {
  const fs::path p = bin_dir() / ("endoproto-" + stage);
  return fs::exists(p) ? p : fs::path();
}

#define ENDOPROTO_REQUIRE_PROGRAM(var, stage)                                   \
  const ::std::filesystem::path var = ::endoproto::hardening::program(stage);   \
  if (var.empty()) GTEST_SKIP() << "endoproto-" << stage << " is not built here"

struct RunOptions {
  std::optional<std::int64_t> max_file_bytes;     // RLIMIT_FSIZE (writes past it fail with EFBIG)
  std::optional<std::int64_t> max_address_bytes;  // RLIMIT_AS
  std::optional<uid_t> as_user;                   // drop to this uid/gid (when run as root)
  std::map<std::string, std::string> env;         // added to the environment
  // Called every millisecond while the child runs; returning true SIGKILLs it.
  std::function<bool()> kill_when;
  double timeout_s = 600;
};

struct RunResult {
  int exit_code = -1;  // when it exited
  int signal = 0;      // when a signal ended it
  std::string err;     // its stderr
  double seconds = 0;
  bool killed_by_us = false;
  double max_rss_mb = 0;  // peak resident memory of the child
};

inline std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline RunResult run(const std::vector<std::string>& argv, const RunOptions& o = {}) {
  const fs::path err_file = fs::temp_directory_path() / ("endoproto-hardening-err-" + std::to_string(::getpid()));
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    const int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
    if (fd >= 0) {
      ::dup2(fd, STDERR_FILENO);
      ::close(fd);
    }
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) ::dup2(null, STDOUT_FILENO);
    // Past the size limit a write fails with EFBIG instead of killing the process with SIGXFSZ,
    // as on a full disk, where it fails with ENOSPC.
    ::signal(SIGXFSZ, SIG_IGN);
    if (o.max_file_bytes) {
      const rlimit r{static_cast<rlim_t>(*o.max_file_bytes), static_cast<rlim_t>(*o.max_file_bytes)};
      ::setrlimit(RLIMIT_FSIZE, &r);
    }
    if (o.max_address_bytes) {
      const rlimit r{static_cast<rlim_t>(*o.max_address_bytes), static_cast<rlim_t>(*o.max_address_bytes)};
      ::setrlimit(RLIMIT_AS, &r);
    }
    if (o.as_user && (::setgid(*o.as_user) != 0 || ::setuid(*o.as_user) != 0)) ::_exit(126);
    for (const auto& [k, v] : o.env) ::setenv(k.c_str(), v.c_str(), 1);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  RunResult r;
  int status = 0;
  rusage usage{};
  for (;;) {
    const pid_t done = ::wait4(pid, &status, WNOHANG, &usage);
    if (done == pid) break;
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if ((o.kill_when && !r.killed_by_us && o.kill_when()) || t > o.timeout_s) {
      ::kill(pid, SIGKILL);
      r.killed_by_us = true;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(o.kill_when ? 200 : 2000));
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.max_rss_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
  r.err = read_all(err_file);
  std::error_code ec;
  fs::remove(err_file, ec);
  return r;
}

inline std::string describe(const RunResult& r) {
  std::ostringstream s;
  s << "exit " << r.exit_code << " signal " << r.signal << " after " << r.seconds << " s, stderr: " << r.err;
  return s.str();
}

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
