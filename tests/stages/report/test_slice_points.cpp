// Point specifications of endoproto-slices, on a hand-made Y centreline whose arc lengths are
// known exactly.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "formats/error.hpp"
#include "stages/report/slice_points.hpp"

using namespace endoproto;
using namespace endoproto::report;

namespace {

CentrelineBranch segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, int n) {
  CentrelineBranch br;
  for (int s = 0; s <= n; ++s) {
    CentrelinePoint p;
    p.position_mm = a + (b - a) * (double(s) / n);
    p.radius_mm = 1.0;
    br.points.push_back(p);
  }
  return br;
}

// Trunk 20 mm along z from the origin, then a 10 mm branch along +x and a 30 mm branch along -x.
Centreline y_centreline() {
  Centreline c;
  const Eigen::Vector3d o(0, 0, 0), b(0, 0, 20);
  c.branches.push_back(segment(o, b, 40));
  c.branches.push_back(segment(b, b + Eigen::Vector3d(10, 0, 0), 20));
  c.branches.push_back(segment(b, b - Eigen::Vector3d(30, 0, 0), 60));
  build_nodes(c);
  return c;
}

}  // namespace

TEST(SlicePoints, KeywordsAndPoints) {
  const Centreline c = y_centreline();
  const auto pts = resolve_points("source; bifurcations ;arc:0;arc:0.5;arc:1; 1.5,-2,3e1", &c, "--points");
  ASSERT_EQ(pts.size(), 6u);
  EXPECT_TRUE(pts[0].position_mm.isApprox(Eigen::Vector3d(0, 0, 0)));
  EXPECT_TRUE(pts[1].position_mm.isApprox(Eigen::Vector3d(0, 0, 20)));
  EXPECT_EQ(pts[1].spec, "bifurcations");
  EXPECT_LT(pts[2].position_mm.norm(), 1e-12);
  // The farthest end is 50 mm away along the trunk and the -x branch: half way is 25 mm, that
  // is 5 mm along the -x branch.
  EXPECT_TRUE(pts[3].position_mm.isApprox(Eigen::Vector3d(-5, 0, 20), 1e-9)) << pts[3].position_mm.transpose();
  EXPECT_TRUE(pts[4].position_mm.isApprox(Eigen::Vector3d(-30, 0, 20), 1e-9));
  EXPECT_TRUE(pts[5].position_mm.isApprox(Eigen::Vector3d(1.5, -2, 30)));
}

TEST(SlicePoints, StraightTubeHasNoBifurcation) {
  Centreline c;
  c.branches.push_back(segment({0, 0, 0}, {0, 0, 10}, 20));
  build_nodes(c);
  EXPECT_TRUE(resolve_points("bifurcations", &c, "--points").empty());
  EXPECT_NEAR((resolve_points("arc:0.25", &c, "--points")[0].position_mm - Eigen::Vector3d(0, 0, 2.5)).norm(), 0.0, 1e-9);
}

TEST(SlicePoints, RefusesBadItemsNamingThem) {
  const Centreline c = y_centreline();
  for (const char* bad : {"arc:1.5", "arc:x", "1,2", "1,2,3,4", "middle", "1,2,nan"}) {
    try {
      resolve_points(bad, &c, "--points");
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("--points"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(resolve_points("source", nullptr, "--points"), std::invalid_argument);
  EXPECT_EQ(resolve_points("1,2,3", nullptr, "--points").size(), 1u);
}

// Truth: the points written (a markups file in RAS, read back in LPS), in file order among the
// typed ones; a file that cannot be read is a FormatError naming it.
TEST(SlicePoints, EntriesFromPointsFiles) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("slice-points-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string mrk = (dir / "p.mrk.json").string();
  std::ofstream(mrk) << "{\"markups\": [{\"type\": \"Fiducial\", \"coordinateSystem\": \"RAS\", \"controlPoints\": "
                        "[{\"position\": [1, 2, 3]}, {\"position\": [-4, 5, 6]}]}]}";
  const auto pts = resolve_points("0,0,1;" + mrk, nullptr, "--points");
  ASSERT_EQ(pts.size(), 3u);
  EXPECT_EQ(pts[1].spec, mrk + "[0]");
  EXPECT_EQ(pts[1].position_mm, Eigen::Vector3d(-1, -2, 3));
  EXPECT_EQ(pts[2].position_mm, Eigen::Vector3d(4, -5, 6));
  EXPECT_THROW(resolve_points((dir / "absent.csv").string(), nullptr, "--points"), FormatError);
  std::filesystem::remove_all(dir);
}
