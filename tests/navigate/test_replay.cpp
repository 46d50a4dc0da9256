// Recording and replay: a scripted session on the S-tube case's duct (push, every controller,
// bending, pause, resume, reset, pulling back) recorded through the Recorder, then replayed by
// the library and by endoproto-simulate --replay: the trajectory's CSV and VTP identical byte
// for byte. A recorded trajectory enters the pipeline's renders like a simulated one, and bad
// logs are refused with one line, nothing written.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <filesystem>
#include <string>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/duct_motion.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/error.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/trajectory_io.hpp"
#include "stages/navigate/recorder.hpp"
#include "stages/simulate/session_replay.hpp"
#include "tests/navigate/navigate_ducts.hpp"
#include "tests/stages/render/render_test_support.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

using namespace endoproto;
using namespace endoproto::nav;
namespace fs = std::filesystem;
namespace ducts = endoproto::testing;
using endoproto::testing::read_all;
using endoproto::testing::RunResult;

namespace {

const endoproto::testing::ScratchFolder kScratch("navigate-replay");

Command make(Command::Kind k, std::uint64_t seq) {
  Command c;
  c.kind = k;
  c.seq = seq;
  return c;
}
Command push(double v, std::uint64_t seq) {
  Command c = make(Command::Kind::Push, seq);
  c.speed_mm_s = v;
  return c;
}
Command controller(NavController n, std::uint64_t seq) {
  Command c = make(Command::Kind::Controller, seq);
  c.controller = n;
  return c;
}
Command bend(double x, double y, std::uint64_t seq) {
  Command c = make(Command::Kind::Bend, seq);
  c.bend_x = x;
  c.bend_y = y;
  return c;
}

// The duct written to files and read back, so that the session and the replays read the same.
struct CaseFiles {
  fs::path grid, centreline;
  DistanceGrid grid_data;
  Centreline centreline_data;
};

CaseFiles write_case(const fs::path& dir, const ducts::Duct& duct) {
  CaseFiles c;
  c.grid = dir / "grid.nrrd";
  c.centreline = dir / "centreline.vtp";
  write_distance_grid(c.grid, duct.grid);
  write_centreline(c.centreline, duct.centreline);
  c.grid_data = read_distance_grid(c.grid);
  c.centreline_data = read_centreline(c.centreline);
  return c;
}

NavigationSettings settings_for(const CaseFiles& c) {
  NavigationSettings s;
  s.grid = c.grid;
  s.centreline = c.centreline;
  s.design_path = "short-10-links.json";
  return s;
}

SessionInputs inputs_for(const CaseFiles& c, const ChainDesign& design) {
  SessionInputs in;
  in.grid = &c.grid_data;
  in.centreline = &c.centreline_data;
  in.design = design;
  return in;
}

// DIR/rec: three links of 10 mm pushed at 10 mm/s for `steps` steps, then paused if asked; the
// recorder's destructor finishes the record.
fs::path record_push(const fs::path& dir, const CaseFiles& files, long steps, bool pause) {
  ChainDesign design;
  design.links.lengths_mm = {10, 10, 10};
  const fs::path rec = dir / "rec";
  Session s(inputs_for(files, design), SessionOptions{});
  Recorder r(rec, settings_for(files), s);
  s.apply(push(10.0, 1));
  s.advance_steps(steps);
  if (pause) s.apply(make(Command::Kind::Pause, 2));
  return rec;
}

// The script: every command kind, controller and bound, a reset in the middle.
void play_script(Session& s) {
  std::uint64_t seq = 1;
  s.apply(push(12.0, seq++));
  s.advance_steps(400);
  s.apply(controller(NavController::Follow, seq++));
  s.advance_steps(1000);
  s.apply(controller(NavController::Agents, seq++));
  s.advance_steps(2000);
  s.apply(controller(NavController::Manual, seq++));
  s.apply(bend(0.5, -0.3, seq++));
  s.advance_steps(1600);
  s.apply(make(Command::Kind::Pause, seq++));
  s.advance_to(100.0);
  s.apply(make(Command::Kind::Resume, seq++));
  s.advance_steps(1000);
  s.apply(push(-12.0, seq++));
  s.advance_steps(3000);
  s.apply(make(Command::Kind::Reset, seq++));
  s.apply(push(10.0, seq++));
  s.apply(controller(NavController::Follow, seq++));
  s.advance_steps(600);
  s.apply(controller(NavController::Manual, seq++));
  s.apply(bend(-1.0, 1.0, seq++));
  s.advance_steps(400);
  s.apply(push(-20.0, seq++));
  s.advance_to(s.time_s() + 1.5);  // back to insertion 0, then held there
  s.apply(controller(NavController::Passive, seq++));
  s.advance_steps(100);
}

}  // namespace

TEST(Replay, RecordedSessionReplaysByteIdentically) {
  const fs::path dir = kScratch.test_dir();
  const CaseFiles files = write_case(dir, ducts::s_tube());
  const ChainDesign design = ducts::short_design();
  const fs::path rec = dir / "rec";
  long recorded_steps = 0;
  {
    Session s(inputs_for(files, design), SessionOptions{});
    Recorder r(rec, settings_for(files), s, 0.0);  // rewritten after every advance
    play_script(s);
    ASSERT_TRUE(s.error().empty()) << s.error();
    recorded_steps = s.step();
    EXPECT_NEAR(s.snapshot().insertion_mm, 0.0, 2 * 20.0 * s.dt_s());
    const auto t0 = std::chrono::steady_clock::now();
    r.write_trajectory();
    const double ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("[recorder] rewrite of %zu samples (CSV and VTP): %.2f ms\n",
                s.trajectory().samples(), ms);
    r.finish();
    EXPECT_EQ(r.segments_ended(), 1);
  }
  for (const char* f : {"commands.jsonl", "design.json", "trajectory.csv", "trajectory.vtp", "trajectory-1.csv",
                        "trajectory-1.vtp"})
    EXPECT_TRUE(fs::is_regular_file(rec / f)) << f;
  EXPECT_TRUE(read_chain_design(rec / "design.json") == design);
  const ChainTrajectory segment1 = read_trajectory_csv(rec / "trajectory-1.csv");
  const ChainTrajectory last = read_trajectory_csv(rec / "trajectory.csv");
  // The recording is not trivial: the chain bent, touched the wall, went in and came back.
  double max_angle = 0.0, max_force = 0.0, max_insertion = 0.0;
  for (const ChainTrajectory* t : {&segment1, &last}) {
    for (double a : t->joint_angle_deg) max_angle = std::max(max_angle, std::abs(a));
    for (double f : t->contact_force_N) max_force = std::max(max_force, f);
    for (double x : t->insertion_mm) max_insertion = std::max(max_insertion, x);
  }
  std::printf("[replay] %ld steps in the last segment; max angle %.2f deg, max link force %.4f N, max insertion %.1f mm\n",
              recorded_steps, max_angle, max_force, max_insertion);
  EXPECT_GT(max_angle, 5.0);
  EXPECT_GT(max_force, 0.0);
  EXPECT_GT(max_insertion, 20.0);

  // The library's replay.
  const ReplaySummary summary = replay_log_file(rec / "commands.jsonl", {}, dir / "lib.csv");
  replay_log_file(rec / "commands.jsonl", {}, dir / "lib.vtp");
  EXPECT_EQ(summary.steps, recorded_steps);
  EXPECT_EQ(summary.commands, 15u);
  EXPECT_TRUE(read_all(dir / "lib.csv") == read_all(rec / "trajectory.csv"));
  EXPECT_TRUE(read_all(dir / "lib.vtp") == read_all(rec / "trajectory.vtp"));

  // The program's.
  const fs::path log = rec / "commands.jsonl";
  for (const char* ext : {".csv", ".vtp"}) {
    const fs::path out = dir / (std::string("cli") + ext);
    const RunResult r = endoproto::testing::run_program("endoproto-simulate", "--replay " + log.string() + " --out " + out.string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(read_all(out) == read_all(rec / (std::string("trajectory") + ext))) << ext;
  }
  // The inputs given on the command line instead of the log's (the case folder moved).
  fs::rename(files.grid, dir / "moved.nrrd");
  RunResult r = endoproto::testing::run_program(
      "endoproto-simulate", "--replay " + log.string() + " --out " + (dir / "none.csv").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("grid.nrrd"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "none.csv"));
  r = endoproto::testing::run_program("endoproto-simulate", "--replay " + log.string() + " --grid " +
                                                                (dir / "moved.nrrd").string() + " --out " +
                                                                (dir / "moved.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(read_all(dir / "moved.csv") == read_all(rec / "trajectory.csv"));
}

TEST(Replay, BadLogsAndFlagsAreRefused) {
  const fs::path dir = kScratch.test_dir();
  const ducts::Duct duct = ducts::straight_tube();
  const CaseFiles files = write_case(dir, duct);
  const fs::path rec = record_push(dir, files, 200, true);
  ChainDesign design;
  design.links.lengths_mm = {10, 10, 10};
  // A second recorder into the same folder is refused: a record is never overwritten.
  {
    Session s(inputs_for(files, design), SessionOptions{});
    EXPECT_THROW({ Recorder again(rec, settings_for(files), s); }, FormatError);
  }
  std::string text = read_all(rec / "commands.jsonl");
  const fs::path bad = dir / "bad.jsonl";
  {
    // A record cut short (the server gone before its end line) replays to its last command's
    // step: here the pause at step 200, where the session stood when closed.
    const std::size_t end = text.rfind("{\"end_step\"");
    ASSERT_NE(end, std::string::npos);
    std::ofstream(dir / "cut.jsonl", std::ios::binary) << text.substr(0, end);
    replay_log_file(dir / "cut.jsonl", {}, dir / "cut.csv");
    EXPECT_TRUE(read_all(dir / "cut.csv") == read_all(rec / "trajectory.csv"));
  }
  {
    // The pause moved earlier: the replayed session stands paused short of the end line.
    std::string t = text;
    t.replace(t.find("\"step\":200"), 10, "\"step\":150");
    std::ofstream(bad, std::ios::binary) << t;
  }
  RunResult r = endoproto::testing::run_program("endoproto-simulate", "--replay " + bad.string() + " --out " + (dir / "x.csv").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(bad.string() + ": end_step"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x.csv"));
  {
    std::string t = text;
    t.replace(t.find("\"type\":\"pause\""), 14, "\"type\":\"pausE\"");
    std::ofstream(bad, std::ios::binary) << t;
  }
  r = endoproto::testing::run_program("endoproto-simulate", "--replay " + bad.string() + " --out " + (dir / "x.csv").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(bad.string() + ": line 3: command.type"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir / "x.csv"));
  // --replay takes the design and the run's settings from the log.
  r = endoproto::testing::run_program("endoproto-simulate", "--replay " + (rec / "commands.jsonl").string() +
                                                                " --design d.json --out " + (dir / "x.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  r = endoproto::testing::run_program("endoproto-simulate", "--grid g.nrrd --centreline c.vtp --out " + (dir / "x.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--design"), std::string::npos) << r.err;
}

// endoproto-render takes a recorded trajectory.csv (with the recorded design.json) as it takes a
// simulated one: the head camera's frames along it and the overview's snapshots.
TEST(Replay, RecordedTrajectoryEntersThePipelineRenders) {
  const fs::path dir = kScratch.test_dir();
  const ducts::Duct duct = ducts::straight_tube(4.0, 80.0);
  const CaseFiles files = write_case(dir, duct);
  render::testing::Tube tube;
  tube.radius = 4.0;
  tube.length = 80.0;
  write_mesh(dir / "duct.vtp", tube.mesh());
  const fs::path rec = record_push(dir, files, 2000, false);
  const ChainTrajectory t = read_trajectory_csv(rec / "trajectory.csv");
  ASSERT_EQ(t.samples(), 101u);  // after step 1, then every 10 ms to 1 s
  const std::string common = "--mesh " + (dir / "duct.vtp").string() + " --centreline " + files.centreline.string() +
                             " --trajectory " + (rec / "trajectory.csv").string() + " --design " +
                             (rec / "design.json").string() + " --size 128x96 --quiet";
  RunResult r = endoproto::testing::run_program("endoproto-render", common + " --every 50 --out " + (dir / "frames").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int frames = 0;
  for (const auto& e : fs::directory_iterator(dir / "frames")) frames += e.path().extension() == ".png";
  EXPECT_EQ(frames, 3);  // samples 0, 50, 100
  r = endoproto::testing::run_program("endoproto-render", common + " --view overview --at 0.5,1 --out " + (dir / "snaps").string());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(dir / "snaps/snapshot_001.png"));
}

// In a breathing duct (samples/motions/breathing-z-10mm.json, the S-tube case's motion) the
// recorded trajectory carries the wall's offset per sample, and the replay, reading the motion
// named by the log, gives the same bytes.
TEST(Replay, BreathingDuctSessionReplaysByteIdentically) {
  const fs::path dir = kScratch.test_dir();
  const CaseFiles files = write_case(dir, ducts::s_tube());
  const fs::path motion_path = fs::path(ENDOPROTO_SOURCE_DIR) / "samples/motions/breathing-z-10mm.json";
  const DuctMotion motion = read_duct_motion(motion_path);
  SessionInputs in = inputs_for(files, ducts::short_design());
  in.motion = &motion;
  NavigationSettings settings = settings_for(files);
  settings.duct_motion = motion_path;
  const fs::path rec = dir / "rec";
  {
    Session s(in, SessionOptions{});
    Recorder r(rec, settings, s);
    s.apply(controller(NavController::Agents, 1));
    s.apply(push(10.0, 2));
    // 10 sin(3 pi / 4) = 7.1 mm along z; tolerance 0.05 mm (the session stops within a step past
    // 1.5 s, where the wall moves by under 0.01 mm)
    s.advance_to(1.5);
    ASSERT_TRUE(s.error().empty()) << s.error();
    EXPECT_NEAR(s.snapshot().wall_offset_mm.z(), 10.0 * std::sin(0.75 * std::numbers::pi), 0.05);
  }
  const ChainTrajectory t = read_trajectory_csv(rec / "trajectory.csv");
  ASSERT_TRUE(t.moving_wall());
  replay_log_file(rec / "commands.jsonl", {}, dir / "replayed.csv");
  EXPECT_TRUE(read_all(dir / "replayed.csv") == read_all(rec / "trajectory.csv"));
}
