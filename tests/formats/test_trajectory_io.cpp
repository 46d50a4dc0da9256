// ChainTrajectory CSV: exact round trip, malformed input named by file and field.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "formats/error.hpp"
#include "formats/trajectory_io.hpp"
#include "tests/support/scratch.hpp"

using namespace endoproto;
namespace fs = std::filesystem;

namespace {

const endoproto::testing::ScratchFolder kScratch("trajectory-io");

fs::path scratch(const std::string& name) { return kScratch.root() / name; }

ChainTrajectory sample_trajectory() {
  ChainTrajectory t;
  t.links = 3;
  for (int i = 0; i < 5; ++i) {
    const double a[3] = {0.1 * i, -1.0 / 3.0 * i, 1e-17 * i};
    const double f[3] = {0.0, 0.25 * i, 1.0 / 7.0};
    t.append(0.001 * i, 2.5 * i, a, f);
  }
  return t;
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

void expect_error(const fs::path& p, const std::string& field) {
  try {
    read_trajectory_csv(p);
    FAIL() << "no error for " << p;
  } catch (const FormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(p.string()), std::string::npos) << what;
    EXPECT_NE(what.find(field), std::string::npos) << what;
  }
}

const char* kHeader = "# endoproto-chain-trajectory v1\ntime_s,insertion_mm,theta_1_deg,force_1_N\n";

}  // namespace

TEST(TrajectoryIo, CsvRoundTripIsExact) {
  const ChainTrajectory t = sample_trajectory();
  const fs::path p = scratch("round.csv");
  write_trajectory_csv(p, t);
  const ChainTrajectory back = read_trajectory_csv(p);
  ASSERT_EQ(back.links, 3);
  ASSERT_EQ(back.samples(), 5u);
  // Truth: the written values; %.17g round-trips doubles exactly.
  EXPECT_EQ(back.time_s, t.time_s);
  EXPECT_EQ(back.insertion_mm, t.insertion_mm);
  EXPECT_EQ(back.joint_angle_deg, t.joint_angle_deg);
  EXPECT_EQ(back.contact_force_N, t.contact_force_N);
  EXPECT_EQ(back.angle_deg(4, 2), -4.0 / 3.0);
}

TEST(TrajectoryIo, InvalidTrajectoryIsNotWritten) {
  ChainTrajectory t = sample_trajectory();
  t.contact_force_N[4] = -1.0;
  const fs::path p = scratch("invalid.csv");
  fs::remove(p);
  try {
    write_trajectory_csv(p, t);
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("contact_force_N[1][2]"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(p));
}

TEST(TrajectoryIo, MalformedFilesNameTheField) {
  const fs::path p = scratch("bad.csv");
  write_text(p, "time_s,insertion_mm\n");
  expect_error(p, "header");
  write_text(p, "# endoproto-chain-trajectory v1\ntime_s,insertion_mm,theta_1_deg,force_2_N\n");
  expect_error(p, "force_1_N");
  write_text(p, std::string(kHeader) + "0,1,2,3\n0.1,1,x,3\n");
  expect_error(p, "row 2, theta_1_deg");
  write_text(p, std::string(kHeader) + "0,1,2\n");
  expect_error(p, "row 1");
  write_text(p, std::string(kHeader) + "0,1,2,3,4\n");
  expect_error(p, "row 1");
  write_text(p, std::string(kHeader) + "0.2,1,2,3\n0.1,1,2,3\n");
  expect_error(p, "time_s[1]");
  write_text(p, std::string(kHeader) + "0,1,nan,3\n");
  expect_error(p, "joint_angle_deg[0][1]");
  write_text(p, std::string(kHeader) + "0,1,2,-3\n");
  expect_error(p, "contact_force_N[0][1]");
  expect_error(scratch("missing.csv"), "missing.csv");
}

TEST(TrajectoryIo, SizeLimitIsCheckedBeforeReading) {
  const fs::path p = scratch("limit.csv");
  write_trajectory_csv(p, sample_trajectory());
  ReadLimits tiny;
  tiny.max_bytes = 16;
  EXPECT_THROW(read_trajectory_csv(p, tiny), FormatError);
  ReadLimits few;
  few.max_elements = 8;
  try {
    read_trajectory_csv(p, few);
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("rows"), std::string::npos) << e.what();
  }
}

TEST(TrajectoryIo, MovingWallColumnsRoundTripExactly) {
  ChainTrajectory t = sample_trajectory();
  for (std::size_t i = 0; i < t.samples(); ++i) {
    const double o[3] = {0.0, 1.0 / 3.0 * double(i), -8.0 * std::sin(double(i))};
    t.append_wall(o, 0.08 * std::cos(double(i)));
  }
  const fs::path p = scratch("wall.csv");
  write_trajectory_csv(p, t);
  const ChainTrajectory r = read_trajectory_csv(p);
  EXPECT_EQ(r.links, 3);
  EXPECT_EQ(r.contact_force_N, t.contact_force_N);
  EXPECT_EQ(r.wall_offset_mm, t.wall_offset_mm);  // 17 digits: exact
  EXPECT_EQ(r.wall_radius_scale, t.wall_radius_scale);
  // A still duct's file has no wall columns, and reads back without them.
  write_trajectory_csv(p, sample_trajectory());
  EXPECT_FALSE(read_trajectory_csv(p).moving_wall());
  // A wall column misnamed.
  write_text(p, "# endoproto-chain-trajectory v1\ntime_s,insertion_mm,theta_1_deg,force_1_N,wall_dx_mm,wall_dy_mm,wall_dz_mm,"
                "wall_scale\n0,0,0,0,0,0,0,0\n");
  expect_error(p, "header");
  // A radius scale at or below -1 collapses the lumen.
  write_text(p, "# endoproto-chain-trajectory v1\ntime_s,insertion_mm,theta_1_deg,force_1_N,wall_dx_mm,wall_dy_mm,wall_dz_mm,"
                "wall_radius_scale\n0,0,0,0,0,0,0,-1\n");
  expect_error(p, "wall_radius_scale[0]");
}
