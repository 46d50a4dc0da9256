// Running endoproto programs from the centreline tests: a scratch folder per test, the real data;
// the programs run through tests/support/process.hpp.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "tests/support/process.hpp"

namespace endoproto::testing {

namespace fs = std::filesystem;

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
