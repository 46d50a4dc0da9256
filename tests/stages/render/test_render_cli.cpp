// endoproto-render --view overview as the pipeline calls it: the centreline picture of a phantom
// (its tubes where the analytic projection puts them, the colour bar's ends the scale's), chain
// snapshots of a trajectory (one file, or a folder for several times), and the refused flag
// combinations (exit 2) and failures (exit 1, one line, no picture).
#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/trajectory_io.hpp"
#include "render_test_support.hpp"
#include "stages/render/overview.hpp"
#include "stages/render/overview_legend.hpp"
#include "stages/render/overview_scene.hpp"
#include "tests/support/process.hpp"

using namespace endoproto;
using namespace endoproto::render;
using endoproto::testing::RunResult;
namespace fs = std::filesystem;

namespace {

class Scratch {
 public:
  Scratch() {
    path_ = fs::temp_directory_path() / ("render-cli-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  RunResult run(const std::string& args) const { return endoproto::testing::run_program("endoproto-render", args); }

 private:
  fs::path path_;
};

// A centreline along +z from `start` (LPS mm), a point every mm over 60 mm, radius(i) at the i-th.
template <class Radius>
Centreline straight_centreline(const Eigen::Vector3d& start, Radius radius) {
  Centreline c;
  CentrelineBranch b;
  for (int i = 0; i <= 60; ++i) {
    CentrelinePoint p;
    p.position_mm = start + Eigen::Vector3d(0, 0, i);
    p.radius_mm = radius(i);
    p.arc_mm = i;
    p.tangent = Eigen::Vector3d::UnitZ();
    b.points.push_back(p);
  }
  b.start_node = 0;
  b.end_node = 1;
  c.branches.push_back(b);
  CentrelineNode s, e;
  s.kind = NodeKind::Source;
  s.position_mm = b.points.front().position_mm;
  e.kind = NodeKind::End;
  e.position_mm = b.points.back().position_mm;
  c.nodes = {s, e};
  return c;
}

// A straight duct along +z and its centreline, radius tapering from 4 to 6 mm over 60 mm.
struct Phantom {
  render::testing::Tube duct;
  Phantom() {
    duct.radius = 6.0;
    duct.length = 60.0;
    duct.offset = Eigen::Vector3d(-140.0, 20.0, 10.0);
  }
  Centreline centreline() const {
    return straight_centreline(duct.offset, [](int i) { return 4.0 + 2.0 * i / 60.0; });
  }
  void write(const Scratch& dir) const {
    write_mesh(dir / "duct.vtp", duct.mesh());
    write_centreline(dir / "cl.vtp", centreline());
  }
};

cv::Vec3b pixel(const cv::Mat& bgr, int x, int y) { return bgr.at<cv::Vec3b>(y, x); }

TEST(RenderCli, OverviewShowsTheCentrelineWhereItsProjectionFallsWithAColourBar) {
  const Scratch dir;
  const Phantom ph;
  ph.write(dir);
  const RunResult r = dir.run("--mesh " + (dir / "duct.vtp") + " --centreline " + (dir / "cl.vtp") +
                        " --view overview --from anterior --size 480x360 --wall-opacity 0 --out " +
                        (dir / "overview.png") + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat img = cv::imread(dir / "overview.png", cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 480);
  ASSERT_EQ(img.rows, 360);
  // The program's framing, from the same inputs as it reads them.
  const SurfaceMesh mesh = read_mesh(dir / "duct.vtp");
  const Centreline cl = read_centreline(dir / "cl.vtp");
  const int view_w = 480 - legend_strip_width(480);
  const OrthoView first = fit_ortho_view(scene_box(mesh, {}), ViewSide::Anterior, view_w, 360);
  const std::vector<TubeSegment> tubes =
      centreline_tubes(cl, default_centreline_tube_radius(cl, first.mm_per_pixel));
  const OrthoView v = fit_ortho_view(scene_box(mesh, tubes), ViewSide::Anterior, view_w, 360);
  const ColourScale scale{ColourMap::Viridis, 4.0, 6.0};
  for (int i = 3; i <= 57; i += 6) {
    const Eigen::Vector2d p = v.project(ph.duct.offset + Eigen::Vector3d(0, 0, i));
    const auto want = scale_colour(scale, 4.0 + 2.0 * i / 60.0);
    const cv::Vec3b got = pixel(img, static_cast<int>(p.x()), static_cast<int>(p.y()));
    // BGR on file; the wall cut away, the axis faces the viewer: the scale's colour.
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(got[2 - c], want[static_cast<std::size_t>(c)], 3.0) << "z + " << i;
  }
  // Superior is up: the +z end is higher in the picture.
  EXPECT_LT(v.project(ph.duct.offset + Eigen::Vector3d(0, 0, 60)).y(), v.project(ph.duct.offset).y());
  // The colour bar: its top row the scale's top colour, its bottom row the bottom colour.
  const int strip = legend_strip_width(480);
  const int bar_x = view_w + std::max(6, strip / 8) + std::max(8, strip / 5) / 2;
  const int y0 = static_cast<int>(0.12 * 360), y1 = static_cast<int>(0.88 * 360) - 1;
  for (auto [y, value] : {std::pair{y0, 6.0}, std::pair{y1, 4.0}}) {
    const auto want = scale_colour(scale, value);
    const cv::Vec3b got = pixel(img, bar_x, y);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(got[2 - c], want[static_cast<std::size_t>(c)]) << "bar row " << y;
  }
}

TEST(RenderCli, ChainSnapshotsAtTheRequestedTimes) {
  const Scratch dir;
  const Phantom ph;
  ph.write(dir);
  ChainDesign d;
  d.links.lengths_mm = {8, 8, 8};
  write_chain_design(dir / "design.json", d);
  ChainTrajectory t;
  t.links = 3;
  const double a0[3] = {0, 0, 0}, f0[3] = {0, 0, 0}, a1[3] = {0, 10, 0}, f1[3] = {0.1, 0.0, 0.3};
  t.append(0.0, 0.0, a0, f0);
  t.append(0.5, 20.0, a0, f0);
  t.append(1.0, 40.0, a1, f1);
  write_trajectory_csv(dir / "traj.csv", t);
  const std::string common = "--mesh " + (dir / "duct.vtp") + " --centreline " + (dir / "cl.vtp") +
                             " --trajectory " + (dir / "traj.csv") + " --design " + (dir / "design.json") +
                             " --view overview --size 320x240 --quiet";
  RunResult r = dir.run(common + " --at 0.5,1 --out " + (dir / "snaps"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat s0 = cv::imread(dir / "snaps/snapshot_000.png"), s1 = cv::imread(dir / "snaps/snapshot_001.png");
  ASSERT_FALSE(s0.empty());
  ASSERT_FALSE(s1.empty());
  EXPECT_EQ(s0.cols, 320);
  EXPECT_GT(cv::norm(s0, s1, cv::NORM_L1), 0.0);
  r = dir.run(common + " --at 1 --out " + (dir / "one.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat one = cv::imread(dir / "one.png");
  ASSERT_FALSE(one.empty());
  EXPECT_EQ(cv::norm(one, s1, cv::NORM_L1), 0.0);  // the same sample, the same framing from another call
  // Several times into one file: side by side in one picture of the size asked for.
  r = dir.run(common + " --at 0,0.5,1 --out " + (dir / "strip.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat strip = cv::imread(dir / "strip.png");
  EXPECT_EQ(strip.cols, 320);
  EXPECT_EQ(strip.rows, 240);
  // A time after the end shows the final state; one before the start is refused: exit 1, one
  // line naming the trajectory, no picture.
  r = dir.run(common + " --at 5 --out " + (dir / "late.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(cv::norm(cv::imread(dir / "late.png"), s1, cv::NORM_L1), 0.0);
  r = dir.run(common + " --at -1 --out " + (dir / "early.png"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("traj.csv"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir / "early.png"));
}

TEST(RenderCli, RefusesFlagsOfTheOtherView) {
  const Scratch dir;
  const Phantom ph;
  ph.write(dir);
  const std::string base = "--mesh " + (dir / "duct.vtp") + " --centreline " + (dir / "cl.vtp");
  EXPECT_EQ(dir.run(base + " --view overview --fov 60 --out " + (dir / "a.png")).exit_code, 2);
  EXPECT_EQ(dir.run(base + " --view overview --at 1 --out " + (dir / "a.png")).exit_code, 2);
  EXPECT_EQ(dir.run(base + " --view overview --out " + (dir / "a.mp4")).exit_code, 2);
  EXPECT_EQ(dir.run(base + " --view overview --from front --out " + (dir / "a.png")).exit_code, 2);
  EXPECT_EQ(dir.run(base + " --from left --out " + (dir / "frames")).exit_code, 2);
  EXPECT_EQ(dir.run(base + " --view overview --range 3,1 --out " + (dir / "a.png")).exit_code, 2);
  EXPECT_FALSE(fs::exists(dir / "a.png"));
  EXPECT_FALSE(fs::exists(dir / "frames"));
}

}  // namespace

namespace {

// A straight duct of radius `radius` along +z and its centreline of the same radius, both
// displaced by `shift` (LPS mm).
void write_straight_duct(const Scratch& dir, const std::string& stem, double radius, const Eigen::Vector3d& shift) {
  render::testing::Tube duct;
  duct.radius = radius;
  duct.length = 60.0;
  duct.offset = Eigen::Vector3d(-140.0, 20.0, 10.0);
  write_mesh(dir / (stem + ".vtp"), duct.mesh());
  // The centreline's radius is the imaged duct's (6 mm), as the simulator saw it.
  const Centreline c = straight_centreline(duct.offset + shift, [](int) { return 6.0; });
  write_centreline(dir / (stem + "-cl.vtp"), c);
}

}  // namespace

TEST(RenderCli, TheHeadCameraSeesTheDuctAsItMoved) {
  const Scratch dir;
  ChainDesign d;
  d.links.lengths_mm = {8, 8, 8};
  write_chain_design(dir / "design.json", d);
  // A run in a breathing, pulsating duct: per sample the duct's offset and radius scale.
  const std::vector<Eigen::Vector3d> offsets = {{0, 0, 0}, {0.5, -0.25, 1.5}, {-0.75, 0.5, -2.0}};
  const std::vector<double> scales = {0.0, 0.05, -0.04};
  const double angles[3][3] = {{0, 0, 0}, {0, 6, 0}, {4, -5, 3}}, f0[3] = {0, 0, 0};
  ChainTrajectory moving;
  moving.links = 3;
  for (std::size_t i = 0; i < 3; ++i) {
    moving.append(0.5 * double(i), 10.0 + 10.0 * double(i), angles[i], f0);
    moving.append_wall(offsets[i].data(), scales[i]);
  }
  write_trajectory_csv(dir / "moving.csv", moving);
  write_straight_duct(dir, "duct", 6.0, Eigen::Vector3d::Zero());
  const std::string flags = " --design " + (dir / "design.json") + " --size 96x72 --quiet";
  RunResult r = dir.run("--mesh " + (dir / "duct.vtp") + " --centreline " + (dir / "duct-cl.vtp") + " --trajectory " +
                        (dir / "moving.csv") + flags + " --out " + (dir / "moving"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (std::size_t i = 0; i < 3; ++i) {
    // The truth: the still camera (the chain placed from the centreline displaced by -o) in the
    // analytic tube of radius R (1 + s), a still mesh, rendered as any static run.
    const std::string stem = "still" + std::to_string(i);
    write_straight_duct(dir, stem, 6.0 * (1.0 + scales[i]), -offsets[i]);
    ChainTrajectory one;
    one.links = 3;
    one.append(0.0, moving.insertion_mm[i], angles[i], f0);
    write_trajectory_csv(dir / (stem + ".csv"), one);
    r = dir.run("--mesh " + (dir / (stem + ".vtp")) + " --centreline " + (dir / (stem + "-cl.vtp")) + " --trajectory " +
                (dir / (stem + ".csv")) + flags + " --out " + (dir / stem));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const cv::Mat want = cv::imread(dir / (stem + "/frame_00000.png"));
    char name[32];
    std::snprintf(name, sizeof name, "moving/frame_%05zu.png", i);
    const cv::Mat got = cv::imread(dir / name);
    ASSERT_FALSE(want.empty());
    ASSERT_FALSE(got.empty());
    // The two differ by the rounding of the shifted camera (1e-14 mm) and of the pulsated vertices
    // (1e-15 mm) and by the refitted tree against the still one, which can only decide a ray that
    // grazes an edge between two facets differently: a few pixels at most, a few levels each.
    // (Measured on this fixture: byte-identical, all three samples.)
    ASSERT_EQ(want.size(), got.size());
    int differing = 0, worst = 0;
    for (int y = 0; y < want.rows; ++y)
      for (int x = 0; x < want.cols; ++x) {
        int d = 0;
        for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(pixel(want, x, y)[c]) - int(pixel(got, x, y)[c])));
        differing += d > 0;
        worst = std::max(worst, d);
      }
    EXPECT_LE(differing, 96 * 72 / 200) << "sample " << i;
    EXPECT_LE(worst, 16) << "sample " << i;
  }
  // The still run's frames are not those of the moving one (the test can fail).
  const cv::Mat first = cv::imread(dir / "moving/frame_00001.png"), still = cv::imread(dir / "still0/frame_00000.png");
  EXPECT_GT(cv::norm(first, still, cv::NORM_L1), 1000.0);
}

TEST(RenderCli, ADuctMotionNeedsARunInAMovingDuct) {
  const Scratch dir;
  ChainDesign d;
  d.links.lengths_mm = {8, 8};
  write_chain_design(dir / "design.json", d);
  write_straight_duct(dir, "duct", 6.0, Eigen::Vector3d::Zero());
  ChainTrajectory still;
  still.links = 2;
  const double a[2] = {0, 0}, f[2] = {0, 0};
  still.append(0.0, 10.0, a, f);
  write_trajectory_csv(dir / "still.csv", still);
  std::ofstream(dir / "motion.json") << R"({"format": "endoproto-duct-motion", "version": 1,
    "breathing": {"axis": [0, 0, 1], "amplitude_mm": 2, "period_s": 1}})";
  const std::string base = "--mesh " + (dir / "duct.vtp") + " --centreline " + (dir / "duct-cl.vtp") + " --design " +
                           (dir / "design.json") + " --duct-motion " + (dir / "motion.json") + " --quiet";
  // A still run's trajectory: exit 1, one line naming it, no frame.
  RunResult r = dir.run(base + " --trajectory " + (dir / "still.csv") + " --out " + (dir / "frames"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("still.csv: wall_dx_mm"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir / "frames"));
  // A flight along the centreline has no time: a usage error.
  r = dir.run("--mesh " + (dir / "duct.vtp") + " --centreline " + (dir / "duct-cl.vtp") + " --duct-motion " +
              (dir / "motion.json") + " --quiet --out " + (dir / "flight"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_FALSE(fs::exists(dir / "flight"));
}

TEST(RenderCli, AGridSequenceMovesTheWallOntoItsBlendedField) {
  const Scratch dir;
  ChainDesign d;
  d.links.lengths_mm = {8, 8, 8};
  write_chain_design(dir / "design.json", d);
  write_straight_duct(dir, "duct", 6.0, Eigen::Vector3d::Zero());
  // Two phases of the duct: the tubes of radius 6 and 7 mm about its axis (distance r - R).
  const Eigen::Vector3d axis(-140.0, 20.0, 10.0);
  for (const auto& [name, radius] : {std::pair{"a.mha", 6.0}, std::pair{"b.mha", 7.0}}) {
    DistanceGrid g;
    g.geometry.size = {73, 73, 73};
    g.geometry.spacing_mm = {0.25, 0.25, 1.0};
    g.geometry.origin_mm = axis + Eigen::Vector3d(-9.0, -9.0, -6.0);
    for (std::int64_t k = 0; k < 73; ++k)
      for (std::int64_t j = 0; j < 73; ++j)
        for (std::int64_t i = 0; i < 73; ++i) {
          const Eigen::Vector3d p = g.geometry.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
          g.distance_mm.push_back(static_cast<float>((p - axis).head<2>().norm() - radius));
        }
    write_distance_grid(dir / name, g);
  }
  std::ofstream(dir / "motion.json") << R"({"format": "endoproto-duct-motion", "version": 1,
    "grid_sequence": {"repeat": "clamp", "frames": [{"time_s": 0, "grid": "a.mha"}, {"time_s": 1, "grid": "b.mha"}]}})";
  // A run whose wall columns are still (a sequence moves the wall through the specification).
  ChainTrajectory moving;
  moving.links = 3;
  const double angles[3] = {0, 5, -3}, f0[3] = {0, 0, 0}, still[3] = {0, 0, 0};
  moving.append(0.5, 20.0, angles, f0);
  moving.append_wall(still, 0.0);
  write_trajectory_csv(dir / "moving.csv", moving);
  const std::string flags = " --design " + (dir / "design.json") + " --size 96x72 --quiet";
  RunResult r = dir.run("--mesh " + (dir / "duct.vtp") + " --centreline " + (dir / "duct-cl.vtp") + " --trajectory " +
                        (dir / "moving.csv") + " --duct-motion " + (dir / "motion.json") + flags + " --out " +
                        (dir / "moving"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The truth: at t = 0.5 the blend's zero is the tube of radius 6.5 mm, the prism scaled to it.
  write_straight_duct(dir, "truth", 6.5, Eigen::Vector3d::Zero());
  ChainTrajectory one = moving;
  one.wall_offset_mm.clear();
  one.wall_radius_scale.clear();
  write_trajectory_csv(dir / "truth.csv", one);
  r = dir.run("--mesh " + (dir / "truth.vtp") + " --centreline " + (dir / "truth-cl.vtp") + " --trajectory " +
              (dir / "truth.csv") + flags + " --out " + (dir / "truth"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const cv::Mat want = cv::imread(dir / "truth/frame_00000.png"), got = cv::imread(dir / "moving/frame_00000.png");
  ASSERT_FALSE(want.empty());
  ASSERT_FALSE(got.empty());
  // The vertices stand on the trilinear blend's zero, within h^2 / (8 r) = 1.2e-3 mm of the
  // analytic 6.5 mm: the hit distances move by as much, the headlight's shading (about 1 / t^2)
  // by 2 dt / t, under 0.3 % at t >= 1 mm, a level or two where the display curve is steep near
  // black. Measured: 77 of 6912 pixels differ, by at most 2 levels.
  int differing = 0, worst = 0;
  for (int y = 0; y < want.rows; ++y)
    for (int x = 0; x < want.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        const int dv = std::abs(int(pixel(want, x, y)[c]) - int(pixel(got, x, y)[c]));
        differing += dv > 0 && c == 0;
        worst = std::max(worst, dv);
      }
  EXPECT_LE(worst, 3);
  EXPECT_LE(differing, 96 * 72 / 20);
  // And it is not the imaged duct's frame.
  const cv::Mat imaged_frame = [&] {
    r = dir.run("--mesh " + (dir / "duct.vtp") + " --centreline " + (dir / "duct-cl.vtp") + " --trajectory " +
                (dir / "truth.csv") + flags + " --out " + (dir / "imaged"));
    return cv::imread(dir / "imaged/frame_00000.png");
  }();
  ASSERT_FALSE(imaged_frame.empty());
  EXPECT_GT(cv::norm(imaged_frame, got, cv::NORM_L1), 1000.0);
}
