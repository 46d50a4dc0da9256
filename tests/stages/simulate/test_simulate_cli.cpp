// endoproto-simulate end to end: the Figure 4 mode, a passive run in a straight tube (analytic
// insertion, no contact), and bad input refused with one line, exit 1, no output left behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/trajectory_io.hpp"
#include "formats/vtk/polydata.hpp"
#include "tests/stages/render/render_test_support.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

using namespace endoproto;
using endoproto::testing::RunResult;
namespace fs = std::filesystem;

namespace {


const endoproto::testing::ScratchFolder kScratch("simulate-cli");

fs::path work_dir() { return kScratch.root(); }

RunResult run(const std::string& args) { return endoproto::testing::run_program("endoproto-simulate", args); }

fs::path write_design(const std::string& name, std::vector<double> lengths) {
  ChainDesign d;
  d.links.lengths_mm = std::move(lengths);
  const fs::path p = work_dir() / name;
  write_chain_design(p, d);
  return p;
}

// A straight tube of radius 4 mm along +z (LPS), z in [-5, 95] mm: phi = r - 4.
void write_tube(const fs::path& grid_path, const fs::path& centreline_path, double cl_offset_mm) {
  DistanceGrid g;
  g.geometry.size = {29, 29, 201};
  g.geometry.spacing_mm = {0.5, 0.5, 0.5};
  g.geometry.origin_mm = {-7, -7, -5};
  g.distance_mm.resize(static_cast<size_t>(g.geometry.voxel_count()));
  for (std::int64_t k = 0; k < 201; ++k)
    for (std::int64_t j = 0; j < 29; ++j)
      for (std::int64_t i = 0; i < 29; ++i) {
        const Eigen::Vector3d p = g.geometry.world_from_index(Eigen::Vector3d(i, j, k));
        g.distance_mm[static_cast<size_t>(g.geometry.linear_index(i, j, k))] =
            static_cast<float>(std::hypot(p.x(), p.y()) - 4.0);
      }
  write_distance_grid(grid_path, g);
  Centreline c;
  CentrelineBranch b;
  for (int z = 0; z <= 80; ++z) {
    CentrelinePoint pt;
    pt.position_mm = Eigen::Vector3d(cl_offset_mm, 0, z);
    pt.radius_mm = 4.0;
    b.points.push_back(pt);
  }
  c.branches.push_back(b);
  build_nodes(c);
  write_centreline(centreline_path, c);
}

}  // namespace

TEST(SimulateCli, StepOrderWritesTrajectoryAndReport) {
  const fs::path design = write_design("three.json", {10, 10, 10});
  const fs::path out = work_dir() / "step.csv", report = work_dir() / "step.json";
  fs::remove(out);
  fs::remove(report);
  const RunResult r = run("--design " + design.string() + " --step-order 5 --duration 0.5 --out " +
                    out.string() + " --report " + report.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const ChainTrajectory t = read_trajectory_csv(out);
  EXPECT_EQ(t.links, 3);
  EXPECT_NEAR(t.time_s.back(), 0.5, 1e-9);
  std::ifstream in(report);
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const char* key : {"controller", "links", "simulated_time_s", "wall_time_s", "real_time_factor",
                          "steps", "reached_depth_mm", "reached_target", "max_contact_force_N",
                          "mean_contact_force_N", "contact_impulse_Ns", "max_penetration_mm",
                          "max_centreline_deviation_mm", "sma_energy_J", "response_time_s",
                          "steady_error_deg"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["links"], 3);
  EXPECT_EQ(j["response_time_s"].size(), 3u);
  EXPECT_GT(j["sma_energy_J"].get<double>(), 0.0);
  // The final angles of the trajectory are those the report measured.
  const double last = t.angle_deg(t.samples() - 1, 3);
  EXPECT_GT(last, 0.0);
}

TEST(SimulateCli, PassiveRunInAStraightTubeAdvancesWithoutContact) {
  const fs::path design = write_design("tube.json", {10, 10, 10});
  const fs::path grid = work_dir() / "tube.mha", cl = work_dir() / "tube-cl.json";
  write_tube(grid, cl, 0.0);
  const fs::path out = work_dir() / "tube.csv", report = work_dir() / "tube-report.json";
  const RunResult r = run("--grid " + grid.string() + " --centreline " + cl.string() + " --design " +
                    design.string() + " --controller passive --insertion-speed 10 --duration 1 --out " +
                    out.string() + " --report " + report.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(report);
  const nlohmann::json j = nlohmann::json::parse(in);
  // Truth: s = v (t - T_ramp / 2) after the 0.05 s half-cosine ramp; tolerance 1e-6 mm.
  const double t_end = j["simulated_time_s"].get<double>();
  EXPECT_NEAR(t_end, 1.0, 1e-3);
  EXPECT_NEAR(j["reached_depth_mm"].get<double>(), 10.0 * (t_end - 0.025), 1e-6);
  // A straight chain on the axis of a 4 mm tube never touches it (link radius 1.5 mm).
  EXPECT_EQ(j["max_contact_force_N"].get<double>(), 0.0);
  EXPECT_LT(j["max_centreline_deviation_mm"].get<double>(), 1e-9);
  EXPECT_EQ(j["controller"], "passive");
  EXPECT_FALSE(j["reached_target"].get<bool>());

  // --depth stops the run once reached.
  const RunResult r2 = run("--grid " + grid.string() + " --centreline " + cl.string() + " --design " +
                     design.string() + " --insertion-speed 10 --depth 5 --duration 2 --out " +
                     out.string() + " --report " + report.string());
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  std::ifstream in2(report);
  const nlohmann::json j2 = nlohmann::json::parse(in2);
  EXPECT_TRUE(j2["reached_target"].get<bool>());
  EXPECT_NEAR(j2["reached_depth_mm"].get<double>(), 5.0, 0.01);  // within one step of travel
}

TEST(SimulateCli, TargetStopsTheRunWhenTheHeadsTipReachesItsBall) {
  // Three 10 mm links on the tube's axis, head's tip at the source (z = 0): pushed at 10 mm/s,
  // the tip is at z = s, the insertion. A target at z = 42 with a 2 mm ball is reached at
  // s = 40 (to one step of travel, 0.005 mm).
  const fs::path design = write_design("target.json", {10, 10, 10});
  const fs::path grid = work_dir() / "target-tube.mha", cl = work_dir() / "target-tube-cl.json";
  write_tube(grid, cl, 0.0);
  const fs::path out = work_dir() / "target.csv", report = work_dir() / "target-report.json";
  const std::string common = "--grid " + grid.string() + " --centreline " + cl.string() + " --design " +
                             design.string() + " --insertion-speed 10 --out " + out.string() +
                             " --report " + report.string();
  const RunResult r = run(common + " --duration 8 --target 0,0,42 --target-radius 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
  EXPECT_TRUE(j["reached_target"].get<bool>());
  EXPECT_NEAR(j["reached_depth_mm"].get<double>(), 40.0, 0.01);
  EXPECT_NEAR(j["time_to_target_s"].get<double>(), 4.025, 1e-3);  // s = v (t - ramp / 2)
  EXPECT_NEAR(j["target_path_arc_mm"].get<double>(), 42.0, 1e-9);
  EXPECT_NEAR(j["closest_approach_mm"].get<double>(), 2.0, 0.01);
  // Off the axis by 1 mm, the ball defaults to the duct's radius at the nearest centreline
  // point (z = 42, radius 4): the tip enters it at its distance sqrt(4^2 - 1^2) short of 42.
  const RunResult off = run(common + " --duration 8 --target 1,0,42");
  ASSERT_EQ(off.exit_code, 0) << off.err;
  j = nlohmann::json::parse(std::ifstream(report));
  EXPECT_NEAR(j["target_radius_mm"].get<double>(), 4.0, 0.05);  // the grid's trilinear phi
  EXPECT_NEAR(j["reached_depth_mm"].get<double>(), 42.0 - std::sqrt(16.0 - 1.0), 0.05);
  // A target out of reach within the run: not reached, the closest approach reported.
  const RunResult far = run(common + " --target 0,0,79 --target-radius 1 --duration 1");
  ASSERT_EQ(far.exit_code, 0) << far.err;
  j = nlohmann::json::parse(std::ifstream(report));
  EXPECT_FALSE(j["reached_target"].get<bool>());
  EXPECT_TRUE(j["time_to_target_s"].is_null());
  EXPECT_NEAR(j["closest_approach_mm"].get<double>(), 79.0 - 9.75, 0.01);
  // Outside the lumen, or malformed: refused.
  const RunResult outside = run(common + " --target 9,0,40");
  EXPECT_EQ(outside.exit_code, 1);
  EXPECT_NE(outside.err.find("--target: lies outside the grid's lumen"), std::string::npos) << outside.err;
  EXPECT_EQ(run(common + " --target 1,2").exit_code, 2);
  EXPECT_EQ(run(common + " --target 0,0,40 --depth 5").exit_code, 2);
}

TEST(SimulateCli, ForcePushAndGravity) {
  // Three 10 mm links (3 mm diameter, the design's density) and the carriage, which weighs as
  // much as link 1, pushed on the tube's axis by 1 mN with nothing touching: s = F t^2 / (2 M).
  // The linearly implicit step updates the position with the new velocity: s_n = a h^2 n (n + 1)
  // / 2 = a t^2 (1 + h / t) / 2, its first-order error, 2.5e-3 here (h = 5e-4 s, t = 0.2 s).
  // Tolerances: 1e-9 relative on the discrete truth, 3e-3 on the continuous one.
  const ChainDesign d = [] {
    ChainDesign c;
    c.links.lengths_mm = {10, 10, 10};
    return c;
  }();
  const fs::path design = write_design("force.json", d.links.lengths_mm);
  const fs::path grid = work_dir() / "force-tube.mha", cl = work_dir() / "force-tube-cl.json";
  write_tube(grid, cl, 0.0);
  const fs::path out = work_dir() / "force.csv", report = work_dir() / "force-report.json";
  const std::string common = "--grid " + grid.string() + " --centreline " + cl.string() + " --design " +
                             design.string() + " --out " + out.string() + " --report " + report.string();
  const RunResult r = run(common + " --insertion-force 0.001 --duration 0.2 --quiet-step 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(std::ifstream(report));
  const double radius_m = 0.5 * d.links.diameter_mm * 1e-3;
  const double link_kg = d.links.density_kg_m3 * std::numbers::pi * radius_m * radius_m * 0.010;
  const double t = j["simulated_time_s"].get<double>(), h = j["dt_s"].get<double>();
  ASSERT_NEAR(t, 0.2, 1e-9);
  const double expected_mm = 1e3 * 0.001 * t * t / (2.0 * 4.0 * link_kg);
  EXPECT_NEAR(j["reached_depth_mm"].get<double>(), expected_mm * (1.0 + h / t), 1e-9 * expected_mm);
  EXPECT_NEAR(j["reached_depth_mm"].get<double>(), expected_mm, 3e-3 * expected_mm);
  EXPECT_EQ(j["insertion_force_N"].get<double>(), 0.001);
  EXPECT_EQ(j["max_contact_force_N"].get<double>(), 0.0);
  // Gravity across the tube (+x, LPS) bends the chain, out of the introducer after 3 s, onto the
  // wall (its 30 mm on joints of 0.6 N mm/rad droop by more than the 2.5 mm of play): contact
  // that the same run without gravity never has (PassiveRunInAStraightTube...).
  const RunResult g = run(common + " --insertion-speed 10 --duration 3 --gravity 9.81,0,0");
  ASSERT_EQ(g.exit_code, 0) << g.err;
  j = nlohmann::json::parse(std::ifstream(report));
  EXPECT_GT(j["max_contact_force_N"].get<double>(), 0.0);
  EXPECT_EQ(j["gravity_m_s2"][0].get<double>(), 9.81);
  EXPECT_EQ(run(common + " --insertion-force 0.001 --insertion-speed 3").exit_code, 2);
  EXPECT_EQ(run(common + " --gravity 0,nan,0").exit_code, 2);
}

TEST(SimulateCli, BadInputIsOneLineExitOneAndNothingWritten) {
  const fs::path grid = work_dir() / "tube2.mha", cl = work_dir() / "tube2-cl.json";
  write_tube(grid, cl, 0.0);
  const fs::path out = work_dir() / "never.csv", report = work_dir() / "never.json";
  auto expect_refused = [&](const std::string& args, const std::string& needle) {
    fs::remove(out);
    fs::remove(report);
    const RunResult r = run(args + " --out " + out.string() + " --report " + report.string());
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(report));
  };
  // Zero length: the design reader names the file and the field.
  const fs::path bad = work_dir() / "bad.json";
  {
    std::ofstream(bad) << R"({"format": "endoproto-chain-design", "version": 1,
                             "links": {"lengths_mm": [10, 0, 10]}})";
  }
  expect_refused("--design " + bad.string() + " --step-order 10", "links.lengths_mm");
  // Nine links of 10 mm pushed in whole do not fit the 80 mm centreline.
  const fs::path long_design = write_design("long.json", std::vector<double>(9, 10.0));
  expect_refused("--grid " + grid.string() + " --centreline " + cl.string() + " --design " +
                     long_design.string() + " --duration 1000", "more links than the duct can hold");
  // The same chain pushed only 40 mm in (the rest stays in the introducer) fits.
  {
    const fs::path out = work_dir() / "long-shallow.csv";
    const RunResult r = run("--grid " + grid.string() + " --centreline " + cl.string() + " --design " +
                         long_design.string() + " --depth 40 --duration 0.02 --out " + out.string());
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(fs::exists(out));
  }
  // A centreline 5 mm off axis lies outside the 4 mm lumen.
  const fs::path off_cl = work_dir() / "off-cl.json";
  write_tube(grid, off_cl, 5.0);
  const fs::path ok_design = write_design("ok.json", {10, 10});
  expect_refused("--grid " + grid.string() + " --centreline " + off_cl.string() + " --design " +
                     ok_design.string(), "outside the grid's lumen");
  // Usage errors (an unknown flag, an illegal value or combination) exit 2 under the shared
  // command-line contract, with nothing written.
  for (const std::string& args : {"--design " + ok_design.string(),
                                  "--design " + ok_design.string() + " --step-order 500",
                                  "--design " + ok_design.string() + " --step-order 5 --dt -1"}) {
    const RunResult r = run(args + " --out " + out.string());
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  const RunResult usage = run("--design " + ok_design.string() + " --step-order 5 --no-such-flag --out " + out.string());
  EXPECT_EQ(usage.exit_code, 2) << usage.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(SimulateCli, VtpTrajectoryAndSnapshotsOfAStraightPush) {
  // Truth: the straight chain on the axis of the tube (x = y = 0), its head starting at the
  // centreline's source z = 0, so at insertion s joint b (1..3) is at z = s - 30 + 10 (b - 1)
  // and the tip at z = s; the .vtp holds it for every sample, beside the CSV's values.
  const fs::path design = write_design("vtp.json", {10, 10, 10});
  const fs::path grid = work_dir() / "vtp-tube.mha", cl = work_dir() / "vtp-tube-cl.json";
  write_tube(grid, cl, 0.0);
  const fs::path out = work_dir() / "push.vtp", frames = work_dir() / "push-frames";
  fs::remove_all(frames);
  const RunResult r = run("--grid " + grid.string() + " --centreline " + cl.string() + " --design " +
                       design.string() + " --insertion-speed 10 --duration 0.5 --out " + out.string() +
                       " --frames " + frames.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const vtk::PolyData d = vtk::read_vtp(out);
  const auto& ins = d.cell_data.at("insertion_mm").values;
  const std::size_t samples = d.points.size() / 4;
  ASSERT_EQ(d.points.size(), samples * 4);
  ASSERT_EQ(d.lines.size(), samples * 3);
  ASSERT_GT(samples, 40u);  // every 10 ms over 0.5 s
  double worst = 0.0;
  for (std::size_t s = 0; s < samples; ++s) {
    const double ins_mm = ins[s * 3];
    for (int k = 0; k <= 3; ++k) {
      const Eigen::Vector3d want(0.0, 0.0, ins_mm - 30.0 + 10.0 * k);
      worst = std::max(worst, (d.points[s * 4 + static_cast<std::size_t>(k)] - want).norm());
    }
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(ins.back(), 4.0);
  // Snapshots: at most 100 PNG files, numbered from 0.
  int pngs = 0;
  for (const auto& e : fs::directory_iterator(frames)) {
    std::ifstream f(e.path(), std::ios::binary);
    char sig[8] = {};
    f.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG") << e.path();
    ++pngs;
  }
  EXPECT_EQ(pngs, static_cast<int>(std::min<std::size_t>(samples, 100)));
  EXPECT_TRUE(fs::exists(frames / "frame_0000.png"));
}

TEST(SimulateCli, DuctMotionIsValidatedAndRecorded) {
  const fs::path design = write_design("motion.json", {10, 10});
  const fs::path grid = work_dir() / "motion-tube.mha", cl = work_dir() / "motion-tube-cl.json";
  write_tube(grid, cl, 0.0);
  auto spec = [&](const std::string& name, const std::string& body) {
    const fs::path p = work_dir() / name;
    std::ofstream(p) << R"({"format": "endoproto-duct-motion", "version": 1, )" << body << "}";
    return p;
  };
  const std::string base = "--grid " + grid.string() + " --centreline " + cl.string() + " --design " + design.string() +
                           " --insertion-speed 10 --duration 0.5";
  const fs::path out = work_dir() / "motion.csv", report = work_dir() / "motion-report.json";
  auto expect_refused = [&](const fs::path& motion, const std::string& field, int code) {
    fs::remove(out);
    fs::remove(report);
    const RunResult r = run(base + " --duct-motion " + motion.string() + " --out " + out.string() + " --report " +
                            report.string());
    EXPECT_EQ(r.exit_code, code) << r.err;
    EXPECT_NE(r.err.find(motion.string() + ": " + field), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(report));
  };
  expect_refused(spec("negative.json", R"("breathing": {"axis": [0, 0, 1], "amplitude_mm": 2, "period_s": -1})"),
                 "breathing.period_s", 1);
  expect_refused(spec("unknown.json", R"("pulsation": {"fraction": 0.1, "period_s": 1, "phase": 0})"),
                 "pulsation.phase", 1);
  // 5 mm sideways takes the tube's entry (radius 4 mm) off the centreline's source.
  expect_refused(spec("outside.json", R"("breathing": {"axis": [1, 0, 0], "amplitude_mm": 5, "period_s": 2})"),
                 "breathing.amplitude_mm", 1);

  // Breathing along the tube's axis by 3 mm over 1 s: the report records the motion and the
  // wall's largest displacement (3 mm at t = 0.25 s, a sample time) and speed (6 pi mm/s at the
  // start), and each trajectory row the duct's offset.
  const fs::path ok = spec("along.json", R"("breathing": {"axis": [0, 0, 2], "amplitude_mm": 3, "period_s": 1})");
  const RunResult r =
      run(base + " --duct-motion " + ok.string() + " --out " + out.string() + " --report " + report.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(report);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["duct_motion"]["breathing"]["axis"][2].get<double>(), 1.0);
  EXPECT_NEAR(j["max_wall_displacement_mm"].get<double>(), 3.0, 1e-9);
  EXPECT_NEAR(j["max_wall_speed_mm_s"].get<double>(), 6.0 * std::numbers::pi, 1e-3);  // first sample at t = dt
  EXPECT_EQ(j["max_contact_force_N"].get<double>(), 0.0);  // the tube slides along its own axis
  const ChainTrajectory t = read_trajectory_csv(out);
  ASSERT_TRUE(t.moving_wall());
  for (std::size_t i = 0; i < t.samples(); ++i)
    EXPECT_NEAR(t.wall_offset_mm[3 * i + 2], 3.0 * std::sin(2.0 * std::numbers::pi * t.time_s[i]), 1e-12);
}

TEST(SimulateCli, ADuctMeshGivesAParaViewSeriesOfTheWallAsItMoved) {
  const fs::path design = write_design("series.json", {10, 10});
  const fs::path grid = work_dir() / "series-tube.mha", cl = work_dir() / "series-tube-cl.json";
  write_tube(grid, cl, 0.0);
  // The imaged wall: a 48-gon prism of circumradius 4 mm along the tube, z in [-5, 95].
  render::testing::Tube tube;
  tube.radius = 4.0;
  tube.length = 100.0;
  tube.offset = Eigen::Vector3d(0, 0, -5);
  const SurfaceMesh imaged = tube.mesh();
  const fs::path mesh = work_dir() / "series-tube.vtp";
  write_mesh(mesh, imaged);
  const fs::path motion = work_dir() / "series-motion.json";
  std::ofstream(motion) << R"({"format": "endoproto-duct-motion", "version": 1,
    "breathing": {"axis": [0, 0, 1], "amplitude_mm": 3, "period_s": 1},
    "pulsation": {"fraction": 0.05, "period_s": 0.5}})";
  const std::string base = "--grid " + grid.string() + " --centreline " + cl.string() + " --design " + design.string() +
                           " --insertion-speed 10 --duration 0.3 --duct-motion " + motion.string() + " --duct-mesh " +
                           mesh.string();
  // Beside a .csv there is no series: a usage error, nothing written.
  const fs::path csv = work_dir() / "series.csv";
  fs::remove(csv);
  RunResult r = run(base + " --out " + csv.string());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_FALSE(fs::exists(csv));

  const fs::path out = work_dir() / "series.vtp", pvd = work_dir() / "series.pvd";
  r = run(base + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(pvd);
  std::stringstream text;
  text << in.rdbuf();
  const std::string x = text.str();
  // 31 samples (the first step's, then every 0.01 s to 0.3 s; at most 100 are written, so every
  // one), each a duct and a chain.
  std::size_t datasets = 0;
  for (std::size_t at = x.find("<DataSet"); at != std::string::npos; at = x.find("<DataSet", at + 1)) ++datasets;
  EXPECT_EQ(datasets, 2u * 31u);
  EXPECT_NE(x.find(R"(part="1" file="series-series/chain_00030.vtp")"), std::string::npos) << x;
  // Each duct where the contact saw it: the prism's wall at R (1 + s(t)) about the axis moved by
  // o(t), s(t) = 0.05 sin(4 pi t), o(t) = 3 sin(2 pi t) along z (the sample's time from the .pvd).
  for (int i : {0, 7, 30}) {
    char name[40];
    std::snprintf(name, sizeof name, "series-series/duct_%05d.vtp", i);
    const std::string key = std::string("file=\"") + name + "\"";
    const std::size_t at = x.rfind("timestep=\"", x.find(key));
    const double t = std::stod(x.substr(at + 10));
    const double s = 0.05 * std::sin(4.0 * std::numbers::pi * t), o = 3.0 * std::sin(2.0 * std::numbers::pi * t);
    const SurfaceMesh moved = read_mesh(work_dir() / name);
    ASSERT_EQ(moved.vertices.size(), imaged.vertices.size());
    std::size_t checked = 0;
    for (std::size_t v = 0; v < imaged.vertices.size(); ++v) {
      const Eigen::Vector3d& a = imaged.vertices[v];
      const double r0 = a.head<2>().norm();
      // Along the centreline's span (z in [0, 80]); beyond its ends the wall moves away from the
      // end point, as the grid's capped duct would.
      if (a.z() < 0.0 || a.z() > 80.0) continue;
      ++checked;
      // The trajectory's columns round the offset and scale to 17 digits, the .vtp to float.
      EXPECT_NEAR(moved.vertices[v].head<2>().norm(), r0 > 0.0 ? 4.0 * (1.0 + s) : 0.0, 1e-5) << name << " " << v;
      EXPECT_NEAR(moved.vertices[v].z(), a.z() + o, 1e-5) << name << " " << v;
    }
    EXPECT_GT(checked, 700u);
  }
}
