// ChainTrajectory as a .vtp: what our own VTK reader finds in it (the peer test
// tests/peers/test_trajectory_vtp_peers.py checks it with VTK itself), and bad input refused
// with the file and field named and nothing written.
#include <gtest/gtest.h>

#include <filesystem>

#include "formats/error.hpp"
#include "formats/trajectory_vtp.hpp"
#include "formats/vtk/polydata.hpp"
#include "tests/support/scratch.hpp"

using namespace endoproto;
namespace fs = std::filesystem;

namespace {

const endoproto::testing::ScratchFolder kScratch("trajectory-vtp");

fs::path scratch(const std::string& name) { return kScratch.root() / name; }

ChainTrajectory sample_trajectory(std::vector<Eigen::Vector3d>& points) {
  ChainTrajectory t;
  t.links = 3;
  for (int i = 0; i < 4; ++i) {
    const double a[3] = {0.1 * i, -1.0 / 3.0 * i, 2.0};
    const double f[3] = {0.0, 0.25 * i, 1.0 / 7.0};
    t.append(0.01 * i, 2.5 * i, a, f);
    for (int k = 0; k <= 3; ++k) points.emplace_back(i, 1.0 / 3.0 * k, 10.0 * k + i);
  }
  return t;
}

}  // namespace

TEST(TrajectoryVtp, HoldsEverySampleAsLinksWithTheirArrays) {
  std::vector<Eigen::Vector3d> pts;
  const ChainTrajectory t = sample_trajectory(pts);
  const fs::path p = scratch("t.vtp");
  write_trajectory_vtp(p, t, pts);
  const vtk::PolyData d = vtk::read_vtp(p);
  ASSERT_EQ(d.points.size(), 16u);
  ASSERT_EQ(d.lines.size(), 12u);
  for (std::size_t i = 0; i < pts.size(); ++i) EXPECT_EQ(d.points[i], pts[i]);
  for (std::size_t s = 0; s < 4; ++s)
    for (std::size_t j = 0; j < 3; ++j) {
      const std::size_t c = s * 3 + j;
      const std::vector<std::int64_t> want{static_cast<std::int64_t>(s * 4 + j), static_cast<std::int64_t>(s * 4 + j + 1)};
      EXPECT_EQ(d.lines[c], want);
      EXPECT_EQ(d.cell_data.at("time_s").values[c], t.time_s[s]);
      EXPECT_EQ(d.cell_data.at("sample").values[c], static_cast<double>(s));
      EXPECT_EQ(d.cell_data.at("link").values[c], static_cast<double>(j + 1));
      EXPECT_EQ(d.cell_data.at("joint_angle_deg").values[c], t.angle_deg(s, static_cast<int>(j + 1)));
      EXPECT_EQ(d.cell_data.at("contact_force_N").values[c], t.force_N(s, static_cast<int>(j + 1)));
      EXPECT_EQ(d.cell_data.at("insertion_mm").values[c], t.insertion_mm[s]);
    }
  EXPECT_EQ(d.point_data.at("time_s").values[5], t.time_s[1]);
  EXPECT_EQ(d.field_strings.at("SPACE"), std::vector<std::string>{"LPS"});
}

TEST(TrajectoryVtp, RefusesAWrongPointCountWithoutWriting) {
  std::vector<Eigen::Vector3d> pts;
  const ChainTrajectory t = sample_trajectory(pts);
  pts.pop_back();
  const fs::path p = scratch("bad.vtp");
  fs::remove(p);
  try {
    write_trajectory_vtp(p, t, pts);
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("points"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.vtp"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(p));
}

TEST(TrajectoryVtp, AMovingDuctsOffsetAndScaleRidePerCell) {
  std::vector<Eigen::Vector3d> pts;
  ChainTrajectory t = sample_trajectory(pts);
  for (int i = 0; i < 4; ++i) {
    const double o[3] = {0.5 * i, -1.0 / 3.0, 8.0 * i};
    t.append_wall(o, 0.02 * i);
  }
  const fs::path p = scratch("moving.vtp");
  write_trajectory_vtp(p, t, pts);
  const vtk::PolyData d = vtk::read_vtp(p);
  const vtk::DataArray& off = d.cell_data.at("wall_offset_mm");
  ASSERT_EQ(off.components, 3);
  ASSERT_EQ(off.tuples(), 12u);
  for (std::size_t s = 0; s < 4; ++s)
    for (std::size_t j = 0; j < 3; ++j) {
      for (std::size_t a = 0; a < 3; ++a) EXPECT_EQ(off.values[3 * (s * 3 + j) + a], t.wall_offset_mm[3 * s + a]);
      EXPECT_EQ(d.cell_data.at("wall_radius_scale").values[s * 3 + j], t.wall_radius_scale[s]);
    }
  // A still duct's file has neither array.
  std::vector<Eigen::Vector3d> pts2;
  write_trajectory_vtp(p, sample_trajectory(pts2), pts2);
  EXPECT_EQ(vtk::read_vtp(p).cell_data.count("wall_offset_mm"), 0u);
}
