// Runs programs from the tests as a user would, in a child process: the endoproto programs with
// their command line, and the faults the hardening tests inject (a file-size limit, another user's
// rights, a memory limit, a SIGKILL at a chosen moment). The exit code, stdout and stderr are
// captured. Header-only, shared by the CLI tests under tests/stages/ and tests/hardening/.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace endoproto::testing {

namespace fs = std::filesystem;

inline fs::path bin_dir() { return ENDOPROTO_BIN_DIR; }

// bin_dir()/name, whether it was built or not.
inline fs::path program_path(const std::string& name) { return bin_dir() / name; }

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
  std::string out;     // its stdout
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

// Runs argv[0] (a path: no search of PATH) with argv.
inline RunResult run(const std::vector<std::string>& argv, const RunOptions& o = {}) {
  // Unique per call: a test may run programs from several threads.
  static std::atomic<unsigned> calls{0};
  const std::string id = std::to_string(::getpid()) + "-" + std::to_string(calls++);
  const fs::path out_file = fs::temp_directory_path() / ("endoproto-test-out-" + id);
  const fs::path err_file = fs::temp_directory_path() / ("endoproto-test-err-" + id);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    for (const auto& [file, fd_to] : {std::pair{&out_file, STDOUT_FILENO}, std::pair{&err_file, STDERR_FILENO}}) {
      const int fd = ::open(file->c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0666);
      if (fd >= 0) {
        ::dup2(fd, fd_to);
        ::close(fd);
      }
    }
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
  r.out = read_all(out_file);
  r.err = read_all(err_file);
  std::error_code ec;
  fs::remove(out_file, ec);
  fs::remove(err_file, ec);
  return r;
}

// Runs a command line through /bin/sh, as typed in a terminal: paths with spaces need quotes.
inline RunResult run_shell(const std::string& command_line, const RunOptions& o = {}) {
  return run({"/bin/sh", "-c", command_line}, o);
}

// Runs the program `name` of this build (endoproto-optimise, ...) with `args`, shell words.
inline RunResult run_program(const std::string& name, const std::string& args, const RunOptions& o = {}) {
  std::string line = "'";  // appended: GCC 12 warns falsely on "literal" + std::string&&
  line += program_path(name).string();
  line += "' ";
  line += args;
  return run_shell(line, o);
}

// The same, failing the running test (it goes on) when this build lacks the program.
inline RunResult run_built_program(const std::string& name, const std::string& args) {
  EXPECT_TRUE(fs::exists(program_path(name))) << program_path(name) << " is missing: build the " << name << " target";
  return run_program(name, args);
}

// Lines of a program's output: its error is one line, its history a header and a row a generation.
inline int line_count(const std::string& text) {
  int n = 0;
  for (const char c : text) n += c == '\n';
  return n;
}

inline std::string describe(const RunResult& r) {
  std::ostringstream s;
  s << "exit " << r.exit_code << " signal " << r.signal << " after " << r.seconds << " s, stderr: " << r.err;
  return s.str();
}

}  // namespace endoproto::testing
