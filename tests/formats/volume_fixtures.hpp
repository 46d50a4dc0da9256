// Test volumes, scratch folders and comparisons shared by the volume encoding tests.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>

#include "formats/error.hpp"
#include "formats/volume.hpp"

namespace endoproto::test {

namespace fs = std::filesystem;

inline constexpr PixelType kAllPixelTypes[] = {PixelType::UInt8, PixelType::Int16, PixelType::UInt16,
                                               PixelType::Float32};

// The geometry every round trip uses: anisotropic, rotated by a non-symmetric matrix, off-origin,
// with different axis sizes so that a swapped axis or a transposed matrix cannot go unnoticed.
inline ImageGeometry rotated_geometry() {
  ImageGeometry g;
  g.size = {7, 5, 3};
  g.spacing_mm = {0.5, 0.8, 1.7};
  g.origin_mm = {12.3, -45.6, 78.9};
  g.direction = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return g;
}

// Distinct values per voxel reaching both ends of the type's range (and, for float32, negative,
// fractional, tiny and huge values).
inline Volume pattern_volume(PixelType type, const ImageGeometry& g = rotated_geometry()) {
  Volume v = make_volume(g, type);
  std::visit(
      [](auto& x) {
        using T = typename std::decay_t<decltype(x)>::value_type;
        for (size_t n = 0; n < x.size(); ++n) {
          if constexpr (std::is_floating_point_v<T>) {
            x[n] = static_cast<T>((double(n) - 40.0) * 1.37);
          } else {
            const double lo = std::numeric_limits<T>::lowest(), hi = std::numeric_limits<T>::max();
            x[n] = static_cast<T>(lo + std::fmod(double(n) * 7919.0, hi - lo + 1.0));
          }
        }
        x.front() = std::numeric_limits<T>::lowest();
        x.back() = std::numeric_limits<T>::max();
        if constexpr (std::is_floating_point_v<T>) {
          x[1] = std::numeric_limits<T>::denorm_min();
          x[2] = T(-0.0);
          x[3] = T(1e-30);
        }
      },
      v.voxels);
  return v;
}

// A fresh, empty folder for one test, removed by the destructor.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("endoproto-" + name + "-" + (info ? std::string(info->name()) : "x") + "-" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& name) const { return path_ / name; }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline void write_all(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Bit-exact voxel comparison (so -0.0, denormals and NaN payloads count).
inline void expect_same_voxels(const Volume& a, const Volume& b) {
  ASSERT_EQ(a.pixel_type(), b.pixel_type());
  std::visit(
      [&](const auto& x) {
        using V = std::decay_t<decltype(x)>;
        const V& y = std::get<V>(b.voxels);
        ASSERT_EQ(x.size(), y.size());
        EXPECT_EQ(0, std::memcmp(x.data(), y.data(), x.size() * sizeof(typename V::value_type)));
      },
      a.voxels);
}

inline void expect_geometry_near(const ImageGeometry& a, const ImageGeometry& b, double tol_mm, double tol_dir) {
  EXPECT_EQ(a.size, b.size);
  EXPECT_LE((a.spacing_mm - b.spacing_mm).cwiseAbs().maxCoeff(), tol_mm);
  EXPECT_LE((a.origin_mm - b.origin_mm).cwiseAbs().maxCoeff(), tol_mm);
  EXPECT_LE((a.direction - b.direction).cwiseAbs().maxCoeff(), tol_dir);
}

// Runs `f`, which must throw FormatError; returns its message.
inline std::string format_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected FormatError, got another exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected FormatError, nothing was thrown";
  return {};
}

// The message names the file and the field ("<file>...: <field>: ...").
#define EXPECT_NAMES(message, file, field)                                   \
  do {                                                                        \
    const std::string m_ = (message);                                         \
    EXPECT_NE(m_.find(fs::path(file).filename().string()), std::string::npos) \
        << "no file name in: " << m_;                                         \
    EXPECT_NE(m_.find(std::string(": ") + (field) + ":"), std::string::npos)  \
        << "no field '" << (field) << "' in: " << m_;                        \
  } while (0)

// The real data folder (read-only, beside the checkout).
inline fs::path aorta_data_dir() { return fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta"; }

// Skips the test when the real data is absent, except under CI (environment variable CI set),
// where missing data must not pass silently.
#define REQUIRE_AORTA_DATA()                                                                  \
  do {                                                                                        \
    if (!fs::exists(::endoproto::test::aorta_data_dir() / "aorta.mha")) {                     \
      if (std::getenv("CI")) FAIL() << "real data missing: " << ::endoproto::test::aorta_data_dir(); \
      GTEST_SKIP() << "real data missing: " << ::endoproto::test::aorta_data_dir();           \
    }                                                                                         \
  } while (0)

}  // namespace endoproto::test
