// endoproto-slices as a program: the files it writes, its manifest, and the command-line contract
// (usage errors exit 2, failures exit 1 with one line and no manifest).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "tests/stages/report/report_test_support.hpp"
#include "tests/support/process.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using endoproto::testing::RunResult;

namespace {

RunResult run(const std::string& args) { return endoproto::testing::run_program("endoproto-slices", args); }

class SlicesCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("endoproto-slices-" + std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
    ImageGeometry g;
    g.size = {32, 28, 24};
    g.spacing_mm = {0.5, 0.5, 0.75};
    g.origin_mm = {-8.0, -7.0, -9.0};
    // A tube of radius 3 mm along z through (1, -1): bright inside.
    const Volume v = endoproto::testing::field_volume(g, [](const Eigen::Vector3d& p) {
      return std::hypot(p.x() - 1.0, p.y() + 1.0) < 3.0 ? 1000.0 : 100.0;
    });
    Volume mask = make_volume(g, PixelType::UInt8);
    for (std::int64_t n = 0; n < g.voxel_count(); ++n) mask.as<std::uint8_t>()[n] = v.value(n) > 500.0;
    write_volume(dir / "volume.mha", v);
    write_volume(dir / "mask.nrrd", mask);
    write_centreline(dir / "cl.vtp", endoproto::testing::straight_centreline({1, -1, -9}, {1, -1, 8.25}, 3.0));
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  std::string p(const std::string& name) const { return (dir / name).string(); }
  fs::path dir;
};

}  // namespace

TEST_F(SlicesCli, WritesThreePlanesPerPointAndAManifest) {
  const RunResult r = run(p("volume.mha") + " --mask " + p("mask.nrrd") + " --centreline " + p("cl.vtp") +
                             " --points 'source;arc:0.5;1,-1,2' --size 200 --out " + p("slices"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream f(dir / "slices" / "slices.json");
  const nlohmann::json m = nlohmann::json::parse(f);
  ASSERT_EQ(m["slices"].size(), 9u);
  for (const auto& s : m["slices"]) {
    const cv::Mat img = cv::imread((dir / "slices" / s["file"].get<std::string>()).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << s["file"];
    EXPECT_EQ(img.cols, s["width"].get<int>());
    EXPECT_EQ(img.rows, s["height"].get<int>());
    EXPECT_EQ(std::max(img.cols, img.rows), 200);
    // The axial slice cuts the tube across: one crossing, and a lumen of about pi 3^2 mm^2 (the
    // mask is on voxels of 0.5 mm, so within the area of a 0.5 mm ring around it).
    if (s["plane"] == "axial" && s["point"] != 0) {
      EXPECT_EQ(s["centreline_crossings"].get<int>(), 1);
      EXPECT_NEAR(s["mask_area_mm2"].get<double>(), M_PI * 9.0, 2.0 * M_PI * 3.0 * 0.5);
    }
  }
  EXPECT_EQ(m["slices"][6]["spec"], "1,-1,2");
}

TEST_F(SlicesCli, UsageErrorsExitTwoFailuresExitOneWithoutManifest) {
  RunResult r = run(p("volume.mha") + " --planes axial,oblique --out " + p("a"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("oblique"), std::string::npos) << r.err;
  r = run(p("volume.mha") + " --points source --out " + p("b"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = run(p("volume.mha") + " --window 5,1 --out " + p("c"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = run(p("volume.mha") + " --no-such-flag --out " + p("d"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = run(p("missing.mha") + " --points 0,0,0 --out " + p("e"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("missing.mha"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir / "e" / "slices.json"));
}
