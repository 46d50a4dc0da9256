// The scratch folder of a test program: <temp>/endoproto-test-<name>-<pid>, so that programs
// running at once never share one, removed once every test has run (a GoogleTest environment's
// tear-down); each test can take a fresh, empty subfolder named after it.
//
//   const endoproto::testing::ScratchFolder kScratch("slice-stack");   // at namespace scope
//   const fs::path d = kScratch.test_dir();                          // in a test
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace endoproto::testing {

class ScratchFolder {
 public:
  explicit ScratchFolder(const std::string& name) : root_(make_root(name)) {
    ::testing::AddGlobalTestEnvironment(new Cleanup(root_));
  }

  // The folder itself, created on first use.
  std::filesystem::path root() const {
    std::filesystem::create_directories(root_);
    return root_;
  }

  // A fresh, empty folder for the running test: <root>/<suite>.<test> (parameterised names
  // keep their '/', hence nested folders).
  std::filesystem::path test_dir() const {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string leaf = info->test_suite_name();  // appended: GCC 12 warns falsely on "literal" + std::string&&
    leaf += '.';
    leaf += info->name();
    const std::filesystem::path d = root_ / leaf;
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    return d;
  }

 private:
  struct Cleanup : ::testing::Environment {
    explicit Cleanup(std::filesystem::path r) : root(std::move(r)) {}
    void TearDown() override {
      std::error_code ec;
      std::filesystem::remove_all(root, ec);
    }
    std::filesystem::path root;
  };

  static std::filesystem::path make_root(const std::string& name) {
    std::string leaf = "endoproto-test-";
    leaf += name;
    leaf += '-';
    leaf += std::to_string(::getpid());
    return std::filesystem::temp_directory_path() / leaf;
  }

  std::filesystem::path root_;
};

}  // namespace endoproto::testing
