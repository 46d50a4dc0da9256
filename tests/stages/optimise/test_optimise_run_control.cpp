// endoproto-optimise's run control as a user meets it: a run beyond the memory budget refused
// before it allocates, a checkpointed run
// resumed (after it was killed) giving the uninterrupted run's outputs byte for byte, and the
// search over MPI ranks (mpirun of Debian's Open MPI) giving the outputs of --threads 1 for any
// ranks x threads, refusing a rank of another build, and failing whole when a rank is lost.
// The same for --cases at levels 2 and 3 (3 small ducts: each (design, case) pair a unit of
// work) and for level 3 in a moving duct (--duct-motion, a case's duct_motion), whose motion is
// part of the run's identity (a checkpoint of another motion is refused).
// Outputs are compared less what a run's timing and process counts change: the history's
// wall-time column and the report's times, rates, threads and ranks.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid_io.hpp"
#include "stages/optimise/phantom_trajectories.hpp"
#include "tests/stages/optimise/mechanical_fixtures.hpp"
#include "tests/stages/optimise/optimise_fixtures.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using endoproto::testing::line_count;
using endoproto::testing::read_all;
using endoproto::testing::RunOptions;
using endoproto::testing::RunResult;
using json = nlohmann::json;

namespace {

const endoproto::testing::ScratchFolder kScratch("optimise-run-control");

fs::path work_dir() { return kScratch.root(); }

std::string q(const fs::path& p) {
  std::string s = "'";
  s += p.string();
  s += "'";
  return s;
}

std::string program() { return q(endoproto::testing::program_path("endoproto-optimise")); }

RunResult sh(const std::string& line, const RunOptions& o = {}) { return endoproto::testing::run_shell(line, o); }

std::string aorta() { return " --centreline " + q(endoproto::testing::shared_data("aorta-centerline.vtp")) + " --frame ras"; }

std::string outputs(const std::string& prefix) {
  const fs::path d = work_dir();
  return " --out " + q(d / (prefix + "-best.json")) + " --history " + q(d / (prefix + "-history.csv")) +
         " --report " + q(d / (prefix + "-report.json")) + " --population-out " + q(d / (prefix + "-population.json"));
}

bool any_output(const std::string& prefix) {
  for (const char* suffix : {"-best.json", "-history.csv", "-report.json", "-population.json"})
    if (fs::exists(work_dir() / (prefix + suffix))) return true;
  return false;
}

// The history less its wall-time column.
std::string history_less_time(const fs::path& p) {
  std::string out, line;
  std::stringstream s(read_all(p));
  while (std::getline(s, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

// The report less what timing and process counts change.
json report_less_timing(const fs::path& p) {
  json j = json::parse(read_all(p));
  std::function<void(json&)> strip = [&](json& v) {
    if (v.is_array())
      for (json& e : v) strip(e);
    if (!v.is_object()) return;
    for (auto it = v.begin(); it != v.end();) {
      const std::string& k = it.key();
      if (k.find("time") != std::string::npos || k.find("per_s") != std::string::npos || k == "threads" ||
          k == "ranks")
        it = v.erase(it);
      else
        strip(*it++);
    }
  };
  strip(j);
  return j;
}

// Every output of run `b` equals run `a`'s, less timings and process counts (--cases writes no
// population).
void expect_same_outputs(const std::string& a, const std::string& b) {
  const fs::path d = work_dir();
  ASSERT_TRUE(fs::exists(d / (a + "-best.json")) && fs::exists(d / (b + "-best.json"))) << a << " vs " << b;
  EXPECT_EQ(read_all(d / (a + "-best.json")), read_all(d / (b + "-best.json"))) << a << " vs " << b;
  EXPECT_EQ(fs::exists(d / (a + "-population.json")), fs::exists(d / (b + "-population.json"))) << a << " vs " << b;
  if (fs::exists(d / (a + "-population.json")))
    EXPECT_EQ(read_all(d / (a + "-population.json")), read_all(d / (b + "-population.json"))) << a << " vs " << b;
  EXPECT_EQ(history_less_time(d / (a + "-history.csv")), history_less_time(d / (b + "-history.csv"))) << a << " vs " << b;
  EXPECT_EQ(report_less_timing(d / (a + "-report.json")), report_less_timing(d / (b + "-report.json"))) << a << " vs " << b;
}

// mechanical_fixtures.hpp's S-curve duct, and a level-2 population to start level 3 from.
// Written once.
struct Duct : endoproto::testing::SCurveDuct {
  fs::path level2_init;
};

const Duct& duct() {
  static const Duct p = [] {
    Duct ph;
    const fs::path d = work_dir();
    static_cast<endoproto::testing::SCurveDuct&>(ph) = endoproto::testing::write_s_curve_duct(d);
    ph.level2_init = d / "l2-population.json";
    const RunResult r = sh(program() + " --level 2 --centreline " + q(ph.centreline) + " --init " + q(ph.design) +
                           " --insertion-speed 25 --population 4 --generations 1 --seed 3 --step-duration 1 --out " +
                           q(d / "l2-best.json") + " --population-out " + q(ph.level2_init));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return ph;
  }();
  return p;
}

// Levels 2 and 3 with small budgets (population 6, 2 generations at 25 mm/s).
std::string mechanical(int level, int generations = 2) {
  const Duct& p = duct();
  std::string a = " --level " + std::to_string(level) + " --centreline " + q(p.centreline) +
                  " --insertion-speed 25 --population 6 --generations " + std::to_string(generations) + " --seed 5";
  if (level == 2) a += " --init " + q(p.design) + " --step-duration 1";
  if (level == 3) a += " --grid " + q(p.grid) + " --init " + q(p.level2_init);
  return a;
}

using endoproto::testing::have_mpirun;
using endoproto::testing::mpirun;

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// A motion file in the work folder: breathing along an LPS axis (mm, s).
fs::path breathing(const std::string& name, const std::string& axis, double amplitude_mm, double period_s) {
  const fs::path p = work_dir() / (name + ".json");
  write_text(p, "{\"format\": \"endoproto-duct-motion\", \"version\": 1, \"breathing\": {\"axis\": [" + axis +
                    "], \"amplitude_mm\": " + std::to_string(amplitude_mm) + ", \"period_s\": " +
                    std::to_string(period_s) + "}}");
  return p;
}

// Three ducts for --cases, tubes of 3 mm radius: duct()'s S-curve, a straight duct of 50 mm and
// a wider S-curve (79 mm), in cases.json (the wider one in a breathing duct of its own, 0.5 mm
// across its lead every second); and outside.json, whose second case's grid is another duct's,
// so that its source lies outside its lumen.
struct CohortFiles {
  fs::path cases, outside;
};

const CohortFiles& cohort() {
  static const CohortFiles files = [] {
    const fs::path d = work_dir();
    const Duct& s = duct();
    const Trajectory straight = straight_trajectory(50.0), wide = s_curve_trajectory(20.0, 8.0);
    write_centreline(d / "straight.json", endoproto::testing::trajectory_centreline(straight, 3.0));
    write_distance_grid(d / "straight.nrrd", endoproto::testing::tube_grid(straight.points_mm, 3.0));
    write_centreline(d / "wide.json", endoproto::testing::trajectory_centreline(wide, 3.0));
    write_distance_grid(d / "wide.nrrd", endoproto::testing::tube_grid(wide.points_mm, 3.0));
    breathing("wide-breathing", "1, 0, 0", 0.5, 1.0);
    const std::string sc = "{\"name\": \"s-curve\", \"centreline\": \"" + s.centreline.filename().string() +
                           "\", \"grid\": \"" + s.grid.filename().string() + "\"}";
    CohortFiles f{d / "cases.json", d / "outside.json"};
    write_text(f.cases, "{\"cases\": [" + sc +
                            ", {\"name\": \"straight\", \"centreline\": \"straight.json\", \"grid\": \"straight.nrrd\"}"
                            ", {\"name\": \"wide\", \"centreline\": \"wide.json\", \"grid\": \"wide.nrrd\", "
                            "\"duct_motion\": \"wide-breathing.json\"}]}");
    write_text(f.outside, "{\"cases\": [" + sc +
                              ", {\"name\": \"astray\", \"centreline\": \"straight.json\", \"grid\": \"wide.nrrd\"}]}");
    return f;
  }();
  return files;
}

// --cases at level 2 (mean) or 3 (worst), small budgets: population 4, 2 generations.
std::string cohort_args(int level) {
  const Duct& p = duct();
  std::string a = " --level " + std::to_string(level) + " --cases " + q(cohort().cases) +
                  " --insertion-speed 25 --population 4 --generations 2 --seed 5";
  if (level == 2) a += " --aggregate mean --init " + q(p.design) + " --step-duration 1";
  if (level == 3) a += " --aggregate worst --init " + q(p.level2_init);
  return a;
}

std::string cohort_outputs(const std::string& prefix) {
  const fs::path d = work_dir();
  return " --out " + q(d / (prefix + "-best.json")) + " --history " + q(d / (prefix + "-history.csv")) +
         " --report " + q(d / (prefix + "-report.json"));
}

json report_of(const std::string& prefix) { return json::parse(read_all(work_dir() / (prefix + "-report.json"))); }

}  // namespace

TEST(OptimiseRunControl, ARunBeyondTheMemoryBudgetIsRefusedBeforeItAllocates) {
  // The population of 10^8 once grew past 11 GB: refused in one line, exit 1, within the
  // program's base memory (200 MiB) and no output.
  RunOptions o;
  o.env["ENDOPROTO_MAX_MEMORY_MB"] = "4096";
  const RunResult r = sh(program() + " --level 1" + aorta() + " --population 100000000 --generations 1" +
                             outputs("huge"),
                         o);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(line_count(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("--population 100000000 and --generations 1 need about"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("beyond the memory budget of 4096 MiB"), std::string::npos) << r.err;
  EXPECT_LT(r.max_rss_mb, 200.0);
  EXPECT_FALSE(any_output("huge"));
  // The paper's run fits a small budget.
  const RunResult ok = sh(program() + " --level 1" + aorta() + " --max-memory-mb 256 --generations 2" + outputs("small"));
  EXPECT_EQ(ok.exit_code, 0) << ok.err;
}

TEST(OptimiseRunControl, AResumedRunEqualsTheUninterruptedOne) {
  const fs::path d = work_dir();
  const std::string common = " --level 1" + aorta() + " --population 60 --generations 12 --seed 4 --threads 2";
  ASSERT_EQ(sh(program() + common + outputs("whole")).exit_code, 0);
  // Stopped after 5 generations, then resumed to 12.
  const fs::path cp = d / "five.ckpt";
  const std::string five = " --level 1" + aorta() + " --population 60 --generations 5 --seed 4 --threads 1";
  ASSERT_EQ(sh(program() + five + " --checkpoint " + q(cp) + outputs("five")).exit_code, 0);
  const RunResult r = sh(program() + common + " --resume " + q(cp) + outputs("resumed"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_outputs("whole", "resumed");
  // Killed as soon as its first checkpoint is written, then resumed with the same command line.
  const fs::path killed_cp = d / "killed.ckpt";
  RunOptions kill_early;
  kill_early.kill_when = [&] { return fs::exists(killed_cp); };
  const std::string checkpointed = common + " --checkpoint " + q(killed_cp);
  const RunResult k = sh(program() + checkpointed + outputs("killed"), kill_early);
  EXPECT_TRUE(k.killed_by_us || k.exit_code == 0);
  if (k.killed_by_us) { EXPECT_FALSE(any_output("killed")); }
  const RunResult again = sh(program() + checkpointed + " --resume " + q(killed_cp) + outputs("killed"));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  expect_same_outputs("whole", "killed");
  // Another run's checkpoint is refused, naming the setting that differs.
  const RunResult other = sh(program() + " --level 1" + aorta() + " --population 60 --generations 12 --seed 5" +
                             " --resume " + q(cp) + outputs("other"));
  EXPECT_EQ(other.exit_code, 1);
  EXPECT_EQ(line_count(other.err), 1) << other.err;
  EXPECT_NE(other.err.find("five.ckpt: run: made by another run: seed=4 (this run: seed=5)"), std::string::npos)
      << other.err;
  EXPECT_FALSE(any_output("other"));
}

TEST(OptimiseRunControl, MpiRanksAndThreadsGiveTheOutputsOfOneThread) {
  if (!have_mpirun()) GTEST_SKIP() << "no /usr/bin/mpirun (scripts/install-deps installs openmpi-bin)";
  for (int level : {2, 3}) {
    const std::string l = std::to_string(level);
    ASSERT_EQ(sh(program() + mechanical(level) + " --threads 1" + outputs("one-" + l)).exit_code, 0);
    const RunResult two = sh(mpirun("-np 2") + program() + mechanical(level) + " --threads 1" + outputs("np2-" + l));
    ASSERT_EQ(two.exit_code, 0) << two.err;
    const RunResult three =
        sh(mpirun("--oversubscribe -np 3") + program() + mechanical(level) + " --threads 2" + outputs("np3-" + l));
    ASSERT_EQ(three.exit_code, 0) << three.err;
    expect_same_outputs("one-" + l, "np2-" + l);
    expect_same_outputs("one-" + l, "np3-" + l);
    EXPECT_EQ(json::parse(read_all(work_dir() / ("np3-" + l + "-report.json")))["ranks"].get<int>(), 3);
  }
}

TEST(OptimiseRunControl, MpiRefusesARankOfAnotherBuildOrLibm) {
  if (!have_mpirun()) GTEST_SKIP() << "no /usr/bin/mpirun";
  // ENDOPROTO_FINGERPRINT_SALT perturbs rank 1's fingerprint, as another libm would.
  const std::string args = mechanical(2) + " --threads 1" + outputs("salted");
  const RunResult r = sh(mpirun("-np 1") + program() + args + " : -np 1 /usr/bin/env ENDOPROTO_FINGERPRINT_SALT=x " +
                         program() + args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("endoproto-optimise: MPI: rank 1 runs another build or libm"), std::string::npos) << r.err;
  EXPECT_FALSE(any_output("salted"));
}

TEST(OptimiseRunControl, ALostRankFailsTheRunWithNoOutput) {
  if (!have_mpirun()) GTEST_SKIP() << "no /usr/bin/mpirun";
  // Rank 1 writes its pid, then becomes the program; it is killed once the first generation's
  // checkpoint exists (the run is then under way).
  const fs::path d = work_dir(), pid = d / "rank1.pid", cp = d / "lost.ckpt";
  const std::string args = mechanical(3, 6) + " --threads 1 --checkpoint " + q(cp) + outputs("lost");
  RunOptions o;
  bool killed = false;
  o.kill_when = [&] {
    if (!killed && fs::exists(cp) && fs::exists(pid)) {
      std::ifstream in(pid);
      int p = 0;
      in >> p;
      if (p > 0) ::kill(p, SIGKILL);
      killed = true;
    }
    return false;
  };
  const RunResult r =
      sh(mpirun("-np 1") + program() + args + " : -np 1 /bin/sh -c \"echo \\$\\$ > " + pid.string() + "; exec " +
             program() + args + "\"", o);
  EXPECT_TRUE(killed) << r.exit_code << "\n" << r.err;
  EXPECT_NE(r.exit_code, 0) << r.err;
  EXPECT_FALSE(any_output("lost"));
}

TEST(OptimiseRunControl, CohortLevels2And3GiveTheSameOutputsOverThreadsAndRanks) {
  for (int level : {2, 3}) {
    const std::string l = "cohort" + std::to_string(level);
    const RunResult one = sh(program() + cohort_args(level) + " --threads 1" + cohort_outputs(l + "-t1"));
    ASSERT_EQ(one.exit_code, 0) << one.err;
    ASSERT_EQ(sh(program() + cohort_args(level) + " --threads 2" + cohort_outputs(l + "-t2")).exit_code, 0);
    expect_same_outputs(l + "-t1", l + "-t2");
    if (!have_mpirun()) continue;
    const RunResult two = sh(mpirun("-np 2") + program() + cohort_args(level) + " --threads 1" + cohort_outputs(l + "-np2"));
    ASSERT_EQ(two.exit_code, 0) << two.err;
    const RunResult three =
        sh(mpirun("--oversubscribe -np 3") + program() + cohort_args(level) + " --threads 2" + cohort_outputs(l + "-np3"));
    ASSERT_EQ(three.exit_code, 0) << three.err;
    expect_same_outputs(l + "-t1", l + "-np2");
    expect_same_outputs(l + "-t1", l + "-np3");
    EXPECT_EQ(report_of(l + "-np3")["ranks"].get<int>(), 3);
  }
}

TEST(OptimiseRunControl, CohortReportGivesEachCaseAndTheirSpread) {
  // The runs of the test above (run here when it was filtered out).
  for (int level : {2, 3}) {
    const std::string l = "cohort" + std::to_string(level) + "-t1";
    if (!fs::exists(work_dir() / (l + "-report.json")))
      ASSERT_EQ(sh(program() + cohort_args(level) + " --threads 1" + cohort_outputs(l)).exit_code, 0);
    const json j = report_of(l);
    EXPECT_EQ(j["level"], level);
    EXPECT_EQ(j["aggregate"], level == 2 ? "mean" : "worst");
    ASSERT_EQ(j["cases"].size(), 3u);
    // Truths: a case's score is its f = 1 / (1 + cost); the aggregate is the mean (level 2) or
    // the worst (level 3) of the scores, and the spread's mean and minimum are theirs (1e-12
    // relative: the same sums in another order).
    double sum = 0.0, worst = 1e300;
    for (const json& k : j["cases"]) {
      EXPECT_DOUBLE_EQ(k["score"].get<double>(), 1.0 / (1.0 + k["cost"].get<double>())) << k["name"];
      sum += k["score"].get<double>();
      worst = std::min(worst, k["score"].get<double>());
    }
    EXPECT_NEAR(j["best"]["score"].get<double>(), level == 2 ? sum / 3.0 : worst, 1e-12);
    EXPECT_NEAR(j["spread"]["score"]["mean"].get<double>(), sum / 3.0, 1e-12);
    EXPECT_DOUBLE_EQ(j["spread"]["score"]["min"].get<double>(), worst);
    EXPECT_EQ(j["cases"][2]["trajectory"]["duct_motion"].is_object(), level == 3);
  }
  // An independent evaluation of level 3's best design on each case: a run of the case alone
  // from that design, whose reference is the design itself, gives the cohort's figures for it.
  const json j = report_of("cohort3-t1");
  const char* const names[] = {"s-curve", "straight", "wide"};
  const std::string files[][3] = {{duct().centreline.string(), duct().grid.string(), ""},
                                  {(work_dir() / "straight.json").string(), (work_dir() / "straight.nrrd").string(), ""},
                                  {(work_dir() / "wide.json").string(), (work_dir() / "wide.nrrd").string(),
                                   (work_dir() / "wide-breathing.json").string()}};
  for (int c = 0; c < 3; ++c) {
    const std::string motion = files[c][2].empty() ? "" : " --duct-motion " + q(files[c][2]);
    const RunResult r = sh(program() + " --level 3 --centreline " + q(files[c][0]) + " --grid " + q(files[c][1]) + motion +
                           " --init " + q(work_dir() / "cohort3-t1-best.json") +
                           " --insertion-speed 25 --population 2 --elite 1 --generations 1 --seed 5 --threads 2" +
                           outputs(std::string("alone-") + names[c]));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json alone = report_of(std::string("alone-") + names[c]);
    EXPECT_EQ(j["cases"][c]["name"], names[c]);
    EXPECT_EQ(j["cases"][c]["cost"], alone["reference"]["cost"]) << names[c];
    EXPECT_EQ(j["cases"][c]["max_contact_force_N"], alone["reference"]["max_contact_force_N"]) << names[c];
  }
}

TEST(OptimiseRunControl, CohortCaseOutsideItsLumenIsRefusedNamingTheCase) {
  const std::string args = " --level 3 --cases " + q(cohort().outside) + " --init " + q(duct().level2_init) +
                           " --insertion-speed 25 --population 4 --generations 1";
  const RunResult r = sh(program() + args + cohort_outputs("astray"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(line_count(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("outside.json: cases[1]: case 'astray': "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("lies outside the grid's lumen"), std::string::npos) << r.err;
  EXPECT_FALSE(any_output("astray"));
  // So is a case whose motion moves its entry out of its lumen (5 mm across a 3 mm radius).
  breathing("far-across", "1, 0, 0", 5.0, 0.5);
  write_text(work_dir() / "far-case.json", "{\"cases\": [{\"name\": \"s-curve\", \"centreline\": \"" +
                                               duct().centreline.filename().string() + "\", \"grid\": \"" +
                                               duct().grid.filename().string() +
                                               "\", \"duct_motion\": \"far-across.json\"}]}");
  const RunResult m = sh(program() + " --level 3 --cases " + q(work_dir() / "far-case.json") + " --init " +
                         q(duct().level2_init) + " --insertion-speed 25" + cohort_outputs("far-case"));
  EXPECT_EQ(m.exit_code, 1) << m.err;
  EXPECT_EQ(line_count(m.err), 1) << m.err;
  EXPECT_NE(m.err.find("far-case.json: cases[0]: case 's-curve': "), std::string::npos) << m.err;
  EXPECT_NE(m.err.find("far-across.json: breathing.amplitude_mm: moves the duct's entry"), std::string::npos) << m.err;
  EXPECT_FALSE(any_output("far-case"));
  // A case without a grid at level 3 is named too, before any simulation.
  write_text(work_dir() / "no-grid.json", "{\"cases\": [{\"centreline\": \"straight.json\"}]}");
  const RunResult g = sh(program() + " --level 3 --cases " + q(work_dir() / "no-grid.json") + " --init " +
                         q(duct().level2_init) + cohort_outputs("no-grid"));
  EXPECT_EQ(g.exit_code, 1) << g.err;
  EXPECT_NE(g.err.find("no-grid.json: cases[0].grid: missing"), std::string::npos) << g.err;
  EXPECT_FALSE(any_output("no-grid"));
}

// Level 3 in a duct breathing 1 mm across its lead every 0.5 s.
std::string moving(int generations = 2) {
  return mechanical(3, generations) + " --duct-motion " + q(breathing("across", "1, 0, 0", 1.0, 0.5));
}

TEST(OptimiseRunControl, Level3UnderMotionIsTheSameOverThreadsAndRanksAndDiffersFromTheStillDuct) {
  ASSERT_EQ(sh(program() + moving() + " --threads 1" + outputs("moving-t1")).exit_code, 0);
  ASSERT_EQ(sh(program() + moving() + " --threads 2" + outputs("moving-t2")).exit_code, 0);
  expect_same_outputs("moving-t1", "moving-t2");
  if (have_mpirun()) {
    const RunResult two = sh(mpirun("-np 2") + program() + moving() + " --threads 1" + outputs("moving-np2"));
    ASSERT_EQ(two.exit_code, 0) << two.err;
    const RunResult three = sh(mpirun("--oversubscribe -np 3") + program() + moving() + " --threads 2" + outputs("moving-np3"));
    ASSERT_EQ(three.exit_code, 0) << three.err;
    expect_same_outputs("moving-t1", "moving-np2");
    expect_same_outputs("moving-t1", "moving-np3");
  }
  // The report records the motion; the still duct's run (same seed and budget) scores otherwise:
  // the reference design, the same in both, meets another wall.
  const json m = report_of("moving-t1");
  EXPECT_EQ(m["trajectory"]["duct_motion"]["breathing"]["amplitude_mm"], 1.0);
  ASSERT_EQ(sh(program() + mechanical(3) + " --threads 2" + outputs("still")).exit_code, 0);
  const json still = report_of("still");
  EXPECT_TRUE(still["trajectory"]["duct_motion"].is_null());
  EXPECT_NE(m["reference"]["cost"], still["reference"]["cost"]);
  EXPECT_NE(m["reference"]["max_contact_force_N"], still["reference"]["max_contact_force_N"]);
  std::printf("  reference design: max contact force %.4g mN moving, %.4g mN still\n",
              1e3 * m["reference"]["max_contact_force_N"].get<double>(),
              1e3 * still["reference"]["max_contact_force_N"].get<double>());
}

TEST(OptimiseRunControl, Level3UnderMotionResumesAsItRanAndRefusesAnotherMotion) {
  const fs::path cp = work_dir() / "moving.ckpt";
  if (!fs::exists(work_dir() / "moving-t1-best.json"))
    ASSERT_EQ(sh(program() + moving() + " --threads 1" + outputs("moving-t1")).exit_code, 0);
  ASSERT_EQ(sh(program() + moving(1) + " --threads 2 --checkpoint " + q(cp) + outputs("moving-first")).exit_code, 0);
  const RunResult r = sh(program() + moving() + " --threads 2 --resume " + q(cp) + outputs("moving-resumed"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_outputs("moving-t1", "moving-resumed");
  // Another motion (or none) is another run.
  const std::string other = " --duct-motion " + q(breathing("other", "1, 0, 0", 0.5, 0.5));
  for (const std::string& args : {mechanical(3) + other, mechanical(3)}) {
    const RunResult o = sh(program() + args + " --resume " + q(cp) + outputs("moving-other"));
    EXPECT_EQ(o.exit_code, 1) << o.err;
    EXPECT_EQ(line_count(o.err), 1) << o.err;
    EXPECT_NE(o.err.find("moving.ckpt: run: made by another run: duct_motion="), std::string::npos) << o.err;
    EXPECT_FALSE(any_output("moving-other"));
  }
}

TEST(OptimiseRunControl, AMotionThatMovesTheEntryOutOfTheLumenIsRefused) {
  // 5 mm across a lumen of 3 mm radius: one line naming the motion's field, exit 1, no output,
  // as endoproto-simulate --duct-motion refuses it.
  const fs::path far = breathing("far", "1, 0, 0", 5.0, 0.5);
  const RunResult r = sh(program() + mechanical(3) + " --duct-motion " + q(far) + outputs("far"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(line_count(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("far.json: breathing.amplitude_mm: moves the duct's entry"), std::string::npos) << r.err;
  EXPECT_FALSE(any_output("far"));
  // Below level 3 there is no contact to move: a usage error.
  EXPECT_EQ(sh(program() + mechanical(2) + " --duct-motion " + q(far) + outputs("far")).exit_code, 2);
}

TEST(OptimiseRunControl, CohortGridsCountAgainstTheMemoryBudget) {
  // Read, a grid takes 12 bytes a voxel, then holds 4. With 69 MiB, 5 MiB beyond the program's
  // 64 MiB base, the S-curve's grid (85 x 71 x 71 voxels: 4.9 MiB read, 1.6 held) and the
  // straight duct's fit; the wide S-curve's (9 MiB to read) does not fit what the first two
  // leave: refused as it is read, one line naming the grid and what the others hold, nothing
  // written.
  const RunResult r = sh(program() + cohort_args(3) + " --max-memory-mb 69" + cohort_outputs("cohort-mem"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(line_count(r.err), 1) << r.err;
  EXPECT_NE(r.err.find("wide.nrrd"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(the grids read so far hold 2 MiB of the memory budget of 69 MiB"), std::string::npos) << r.err;
  EXPECT_FALSE(any_output("cohort-mem"));
}
