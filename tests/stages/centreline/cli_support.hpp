// Running endoproto programs from the centreline tests: a scratch folder per test and a command
// runner that captures the exit code, stdout and stderr.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace endoproto::testing {

namespace fs = std::filesystem;

inline fs::path program(const std::string& name) { return fs::path(ENDOPROTO_BIN_DIR) / name; }

struct Run {
  int code = -1;
  std::string out, err;
};

inline std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Runs `exe args` in a shell with stdout and stderr captured into `dir`.
inline Run run(const fs::path& dir, const std::string& exe, const std::string& args) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string cmd = program(exe).string() + " " + args + " > " + out.string() + " 2> " + err.string();
  const int status = std::system(cmd.c_str());
  Run r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

// A fresh scratch folder named after the running test, removed by the destructor.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& prefix) {
    path_ = fs::temp_directory_path() /
            (prefix + "-" + std::to_string(::getpid()) + "-" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

inline fs::path aorta_dir() { return fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta"; }

// True when the real data is there; under CI its absence is a failure, elsewhere a skip.
inline bool have_aorta() {
  if (fs::exists(aorta_dir() / "aorta-final-levelset.mha")) return true;
  if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << aorta_dir();
  return false;
}

}  // namespace endoproto::testing
