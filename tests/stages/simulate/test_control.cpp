// The control figures of the specification, on the real MR angiogram (../shared/data/vmtk-aorta/
// aorta.mha) and on a tortuous phantom (a helix), each duct made here by the earlier stages'
// programs (endoproto-phantom, endoproto-devoxelise, endoproto-centreline): the same chain
// design pushed to the end of the duct's longest path by the passive, follow and agents
// controllers.
//   follow   keeps the penetration under 0.05 mm (it plans the links onto the centreline)
//   agents   lowers both the peak and the mean contact force by at least 30 % against passive,
//            and still reaches the end, wherever the passive chain loads the wall: its mean
//            contact force is at least the agents' sensing threshold (threshold_N). Where it does
//            not, there is nothing to relieve, and the agents must not load the wall themselves:
//            their peak and mean stay within 10 % (or one threshold) of the passive run's.
// The measured figures are printed.
//
// Trajectory follow-up and multi-agent control pushing one design (links of 6 mm and 3 mm
// diameter, every other value at its documented default) to the end of the aorta and of a
// tortuous phantom, implicit integrator at 5e-4 s, 10 mm/s. Measured (one core, 2 to 6 s per
// run on the helix):
//   helix (35 links, to 217.5 mm): passive peak 64.1 mN, mean 27.2 mN; follow peak 27.0 mN,
//     mean 10.2 mN, penetration 0.020 mm, SMA 66.8 J; agents peak 35.5 mN, mean 13.9 mN
//     (-45%, -49%), SMA 54.7 J.
//   aorta (12 links, to 79.1 mm): passive peak 4.4 mN, mean 0.11 mN; follow peak 24.6 mN,
//     penetration 0.019 mm; agents the same as passive.
// The aorta's wall is not loaded: the passive chain, straight, runs down the aorta into the
// left common iliac artery (the branch in its line) touching with its head alone, sliding along
// the wall for 2.8 s at 0.3 mN on average, with one 4.4 mN peak 0.16 s in, before any SMA joint
// can answer (its response time is about 0.4 s); the joints' springs bend it into the iliac at
// forces of that order (0.6 N mm/rad per joint, levers of 30 to 60 mm). Thicker chains (4 to
// 7 mm), slower pushes (3 mm/s) and the retrograde approach (from an iliac end up the aorta)
// load it no more: peaks of 0.5 to 3.6 mN, means of 0.03 to 0.12 mN. A more sensitive sensor
// (0.1 mN) halves the mean but swings the head into the opposite wall (peak 3 to 11 mN), as
// does a larger yield gain (2: peak 23 mN).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid_io.hpp"
#include "stages/simulate/duct_run.hpp"
#include "stages/simulate/moving_wall.hpp"
#include "tests/support/process.hpp"

using namespace endoproto;
using namespace endoproto::sim;
namespace fs = std::filesystem;

namespace {

const fs::path kBin = ENDOPROTO_BIN_DIR;
const fs::path kAorta = fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta";

class Scratch {
 public:
  explicit Scratch(const std::string& name)
      : path_(fs::temp_directory_path() / ("endoproto-control-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string operator/(const std::string& f) const { return (path_ / f).string(); }

 private:
  fs::path path_;
};

// Runs an endoproto program; returns its stderr when it fails, "" on success.
std::string run(const std::string& program, const std::string& args) {
  const endoproto::testing::RunResult r = endoproto::testing::run_program(program, args);
  return r.exit_code == 0 ? "" : program + " failed: " + r.err;
}

bool have(const std::string& program) { return fs::exists(kBin / program); }

struct Duct {
  DistanceGrid grid;
  Centreline centreline;
};

// Grid and centreline from a volume: devoxelise at `iso` (with its options), then the
// centreline stage on the grid and mesh.
std::string make_duct(const std::string& volume, const std::string& devoxelise_args, const Scratch& dir, Duct& duct) {
  std::string e = run("endoproto-devoxelise",
                      volume + " " + devoxelise_args + " --mesh " + (dir / "mesh.vtp") + " --grid " + (dir / "grid.nrrd"));
  if (!e.empty()) return e;
  e = run("endoproto-centreline", (dir / "grid.nrrd") + " --mesh " + (dir / "mesh.vtp") + " --out " + (dir / "centreline.json"));
  if (!e.empty()) return e;
  duct.grid = read_distance_grid(dir / "grid.nrrd");
  duct.centreline = read_centreline(dir / "centreline.json");
  return "";
}

// The chain of every run: links of 6 mm and 3 mm diameter (the default design's) with every other
// value at its documented default, as many as the duct's longest path holds with a margin.
ChainDesign chain_design(int links) {
  ChainDesign d;
  d.links.lengths_mm.assign(static_cast<size_t>(links), 6.0);
  return d;
}

struct Figures {
  DuctRunResult r;
  double wall_s = 0.0;
};

Figures push(const Duct& duct, const ChainDesign& design, ControllerType controller, double depth_mm,
             double speed_mm_s) {
  SimulationModel model = model_from_design(design, "design");
  const DuctEntry entry = duct_entry(duct.centreline, duct.grid, chain_length_mm(design), 0.5 * design.links.diameter_mm, "centreline");
  place_at_entry(model, entry);
  DuctRunOptions o;
  o.sim.grid = &duct.grid;
  o.sim.integrator = Integrator::Implicit;
  o.sim.dt_s = implicit_time_step(model);
  o.sim.base = BaseDrive::Speed;
  o.sim.insertion_speed_m_s = speed_mm_s * 1e-3;
  o.sim.max_insertion_force_N = design.base.max_insertion_force_N;
  o.controller = controller;
  o.depth_mm = depth_mm;
  o.duration_s = 3.0 * depth_mm / speed_mm_s;  // room for a slowed or stalled push
  o.sample_period_s = 0.05;
  const auto t0 = std::chrono::steady_clock::now();
  Figures f;
  f.r = run_in_duct(model, duct.centreline, entry, o);
  f.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

void print(const char* duct, const char* name, const Figures& f) {
  std::printf("[%s %-7s] reached %6.1f mm%s | contact force max %.4f N mean %.4f N | impulse %.4f N s | "
              "penetration max %.4f mm | centreline deviation max %.2f mm | SMA %.2f J | %ld steps, wall %.1f s\n",
              duct, name, f.r.reached_depth_mm, f.r.reached_target ? " (end)" : (f.r.stalled ? " (stalled)" : ""),
              f.r.max_contact_force_N, f.r.mean_contact_force_N, f.r.contact_impulse_Ns, f.r.max_penetration_mm,
              f.r.max_centreline_deviation_mm, f.r.sma_energy_J, f.r.steps, f.wall_s);
}

struct Runs {
  Figures passive, follow, agents;
};

// The follow run, or the passive and agents runs.
Runs push_all(const char* name, const Duct& duct, double speed_mm_s, bool with_agents) {
  const DuctPath path = farthest_path(duct.centreline);
  const double longest = path.arc_mm.back();
  // The head stops one link short of the path's end (the duct's opening at the grid border).
  const int links = static_cast<int>((longest - 12.0) / 6.0);
  const ChainDesign design = chain_design(links);
  const double depth = longest - 6.0;
  std::printf("[%s] longest path %.1f mm, %d links of 6 mm, pushed to %.1f mm at %.0f mm/s\n", name, longest, links,
              depth, speed_mm_s);
  Runs r;
  if (!with_agents) {
    r.follow = push(duct, design, ControllerType::Follow, depth, speed_mm_s);
    print(name, "follow", r.follow);
    return r;
  }
  r.passive = push(duct, design, ControllerType::Passive, depth, speed_mm_s);
  print(name, "passive", r.passive);
  r.agents = push(duct, design, ControllerType::Agents, depth, speed_mm_s);
  print(name, "agents", r.agents);
  std::printf("[%s] agents / passive: peak force %.3f, mean force %.3f\n", name,
              r.agents.r.max_contact_force_N / r.passive.r.max_contact_force_N,
              r.agents.r.mean_contact_force_N / r.passive.r.mean_contact_force_N);
  return r;
}

void check_follow(const Runs& r) {
  EXPECT_TRUE(r.follow.r.reached_target);
  EXPECT_LT(r.follow.r.max_penetration_mm, 0.05);
}

// The relief where the passive chain loads the wall (its mean force at least the agents'
// threshold); otherwise, agents that load it no more than the passive chain does.
void check_agents(const Runs& r, bool must_be_loaded) {
  EXPECT_TRUE(r.agents.r.reached_target);
  const double threshold = ChainDesign{}.controller.agents.threshold_N;  // the runs' design
  const bool loaded = r.passive.r.mean_contact_force_N >= threshold;
  if (must_be_loaded) { EXPECT_TRUE(loaded) << "the passive chain does not load this duct's wall"; }
  if (loaded) {
    EXPECT_LE(r.agents.r.max_contact_force_N, 0.7 * r.passive.r.max_contact_force_N);
    EXPECT_LE(r.agents.r.mean_contact_force_N, 0.7 * r.passive.r.mean_contact_force_N);
    return;
  }
  std::printf("passive mean contact force %.4f N, below the agents' threshold %.4f N: nothing to relieve\n",
              r.passive.r.mean_contact_force_N, threshold);
  EXPECT_LE(r.agents.r.max_contact_force_N,
            std::max(1.1 * r.passive.r.max_contact_force_N, r.passive.r.max_contact_force_N + threshold));
  EXPECT_LE(r.agents.r.mean_contact_force_N,
            std::max(1.1 * r.passive.r.mean_contact_force_N, r.passive.r.mean_contact_force_N + threshold));
}

// The scan's lumen segmentation (aorta-final-levelset.mha, on the scan's grid, negative inside),
// devoxelised at its zero level as test_centreline_aorta does: the aorta and both iliac
// arteries. The raw intensities (aorta.mha at the half-maximum level 1050) also bring in side
// vessels narrower than the chain, where the farthest path would lead.
std::string aorta_duct(const Scratch& dir, Duct& duct) {
  return make_duct((kAorta / "aorta-final-levelset.mha").string(), "--inside below --iso 0 --threads 1", dir, duct);
}

}  // namespace

TEST(Control, AortaFollowReachesTheEndOffTheWall) {
  if (!fs::exists(kAorta / "aorta.mha")) GTEST_SKIP() << "no " << kAorta;
  for (const char* p : {"endoproto-devoxelise", "endoproto-centreline"})
    if (!have(p)) GTEST_SKIP() << p << " is not built";
  const Scratch dir("aorta-follow");
  Duct duct;
  const std::string e = aorta_duct(dir, duct);
  ASSERT_TRUE(e.empty()) << e;
  check_follow(push_all("aorta", duct, 10.0, false));
}

TEST(Control, AortaAgentsRelieveTheWallWhereItIsLoaded) {
  if (!fs::exists(kAorta / "aorta.mha")) GTEST_SKIP() << "no " << kAorta;
  for (const char* p : {"endoproto-devoxelise", "endoproto-centreline"})
    if (!have(p)) GTEST_SKIP() << p << " is not built";
  const Scratch dir("aorta-agents");
  Duct duct;
  const std::string e = aorta_duct(dir, duct);
  ASSERT_TRUE(e.empty()) << e;
  check_agents(push_all("aorta", duct, 10.0, true), false);
}

// The tortuous phantom: a helix of 1.25 turns, radius 20 mm and pitch 80 mm (curvature radius
// 28 mm, torsion 0.023 rad/mm), lumen radius 3 mm, at 0.5 mm spacing with the phantom's noise.
// A tighter coil is out of this chain's reach: with the joint axes alternating, one axis type
// carries a bend in its plane alone, so each of its joints turns by 2 L kappa, and the 30 degree
// stops hold 6 mm links to a curvature radius above 23 mm. The springs hold less: fully
// austenitic, one pulls its joint to a k_A p / (k_sheath + a^2 k_A) = 12.5 degrees against the
// sheath (lever a 1 mm, k_A 139 N/m, prestrain p 1 mm, k_sheath 0.5 N mm/rad), a curvature
// radius of 55 mm. On this helix follow's bending joints, ordered up to 22 degrees, stop at 13
// to 16 (measured, with their springs held at the overheat cap), so its links lie 1.6 mm off the
// centreline instead of the 0.6 mm its plan leaves and bear on the wall: its 10 mN mean. Its
// penetration stays within the figure; no contact at all would need a stronger actuator.
std::string helix_duct(const Scratch& dir, Duct& duct) {
  const std::string e = run("endoproto-phantom",
                            "--shape helix --radius 3 --helix-radius 20 --pitch 80 --turns 1.25 --size 104,104,240 "
                            "--spacing 0.5 --seed 5 --threads 1 --out " +
                                (dir / "volume.mha") + " --truth " + (dir / "truth"));
  if (!e.empty()) return e;
  // Lumen 1000, background 100 (the phantom's defaults): the wall is at the 550 level.
  return make_duct(dir / "volume.mha", "--iso 550 --threads 1", dir, duct);
}

TEST(Control, TortuousPhantomFollowReachesTheEndOffTheWall) {
  for (const char* p : {"endoproto-phantom", "endoproto-devoxelise", "endoproto-centreline"})
    if (!have(p)) GTEST_SKIP() << p << " is not built";
  const Scratch dir("helix-follow");
  Duct duct;
  const std::string e = helix_duct(dir, duct);
  ASSERT_TRUE(e.empty()) << e;
  check_follow(push_all("helix", duct, 10.0, false));
}

TEST(Control, TortuousPhantomAgentsRelieveTheWall) {
  for (const char* p : {"endoproto-phantom", "endoproto-devoxelise", "endoproto-centreline"})
    if (!have(p)) GTEST_SKIP() << p << " is not built";
  const Scratch dir("helix-agents");
  Duct duct;
  const std::string e = helix_duct(dir, duct);
  ASSERT_TRUE(e.empty()) << e;
  check_agents(push_all("helix", duct, 10.0, true), true);
}

namespace {

// One push of the S-tube case's chain (samples/designs/short-10-links.json) as endoproto-simulate
// runs it: implicit at its step with quiet steps, 8 mm/s for 6 s; in the still duct or with `wall`.
DuctRunResult push_s_tube(const Duct& duct, ControllerType controller, MovingWall* wall) {
  const ChainDesign design = read_chain_design(fs::path(ENDOPROTO_SOURCE_DIR) / "samples/designs/short-10-links.json");
  SimulationModel model = model_from_design(design, "design");
  const double speed_mm_s = 8.0, duration_s = 6.0;
  const DuctEntry entry = duct_entry(duct.centreline, duct.grid, std::min(chain_length_mm(design), speed_mm_s * duration_s),
                                     0.5 * design.links.diameter_mm, "centreline");
  place_at_entry(model, entry);
  if (wall) {
    wall->set_entry(model.contact.entry_point_m * 1e3, entry.tangent);
    check_entry_stays_in_lumen(*wall, model.contact.entry_point_m * 1e3, duration_s);
  }
  DuctRunOptions o;
  o.sim.grid = &duct.grid;
  o.sim.wall = wall;
  o.sim.integrator = Integrator::Implicit;
  o.sim.dt_s = stable_time_step(model, true, Integrator::Implicit);
  o.sim.quiet_step_s = quiet_time_step(model);
  o.sim.base = BaseDrive::Speed;
  o.sim.insertion_speed_m_s = speed_mm_s * 1e-3;
  o.sim.max_insertion_force_N = design.base.max_insertion_force_N;
  o.controller = controller;
  o.duration_s = duration_s;
  return run_in_duct(model, duct.centreline, entry, o);
}

}  // namespace

// The paper's argument for its agents: trajectory follow-up "is only valid if the inspected
// channel has a constant geometry", not under breathing. The S-tube case's duct (its phantom,
// devoxelised and its centreline extracted as the pipeline does) breathing along z (the leads'
// axis) by 10 mm over 4 s: follow, planning on the centreline as imaged, loads the wall more than
// in the still duct, and the agents, reacting to the contact they sense, keep the peak and the
// mean contact force at least 30 % below follow's and passive's. Measured (the same figures as
// endoproto-simulate's): still passive peak 16.4 mN mean 3.88 mN, follow 6.57 / 0.838, agents
// 6.45 / 0.677; breathing passive 17.6 / 2.89, follow 25.1 / 3.67, agents 9.00 / 1.21. At 8 mm
// the figure holds (agents' peak 0.68 of follow's), at 5 mm it does not (follow's mean 0.56 mN
// against the agents' 0.66 mN: the S-tube's bends stay within its plan's play).
TEST(Control, BreathingSTubeAgentsRelieveTheWallFollowLoads) {
  for (const char* p : {"endoproto-phantom", "endoproto-devoxelise", "endoproto-centreline"})
    if (!have(p)) GTEST_SKIP() << p << " is not built";
  const Scratch dir("s-tube-breathing");
  std::string e = run("endoproto-phantom",
                      "--shape s-tube --size 96,96,128 --spacing 0.5 --radius 4 --noise 30 --bias 0.1 --seed 1 --out " +
                          (dir / "volume.mha") + " --truth " + (dir / "truth"));
  ASSERT_TRUE(e.empty()) << e;
  Duct duct;
  e = make_duct(dir / "volume.mha", "--quiet", dir, duct);
  ASSERT_TRUE(e.empty()) << e;
  DuctMotion motion;
  motion.breathing = BreathingMotion{Eigen::Vector3d::UnitZ(), 10.0, 4.0, 0.0, 0.0};
  motion.where = "breathing";
  MovingWall wall(motion, duct.grid, duct.centreline);
  DuctRunResult r[2][3];
  const ControllerType controllers[3] = {ControllerType::Passive, ControllerType::Follow, ControllerType::Agents};
  for (int moving = 0; moving < 2; ++moving)
    for (int c = 0; c < 3; ++c) {
      r[moving][c] = push_s_tube(duct, controllers[c], moving ? &wall : nullptr);
      std::printf("[s-tube %s %-7s] reached %.1f mm | contact force max %.4f N mean %.5f N | penetration %.4f mm | SMA %.2f J\n",
                  moving ? "breathing" : "still", c == 0 ? "passive" : c == 1 ? "follow" : "agents",
                  r[moving][c].reached_depth_mm, r[moving][c].max_contact_force_N, r[moving][c].mean_contact_force_N,
                  r[moving][c].max_penetration_mm, r[moving][c].sma_energy_J);
    }
  const DuctRunResult &passive = r[1][0], &follow = r[1][1], &agents = r[1][2];
  for (const DuctRunResult* x : {&passive, &follow, &agents}) EXPECT_NEAR(x->reached_depth_mm, 47.8, 0.1);
  EXPECT_NEAR(follow.max_wall_displacement_mm, 10.0, 1e-6);
  // Follow loads the moving wall more than the still one.
  EXPECT_GT(follow.max_contact_force_N, 1.5 * r[0][1].max_contact_force_N);
  EXPECT_GT(follow.mean_contact_force_N, 1.5 * r[0][1].mean_contact_force_N);
  // The agents keep both at least 30 % below follow's and passive's.
  for (const DuctRunResult* other : {&passive, &follow}) {
    EXPECT_LE(agents.max_contact_force_N, 0.7 * other->max_contact_force_N);
    EXPECT_LE(agents.mean_contact_force_N, 0.7 * other->mean_contact_force_N);
  }
}
