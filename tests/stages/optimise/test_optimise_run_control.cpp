// endoproto-optimise's run control as a user meets it: a run beyond the memory budget refused
// before it allocates, a checkpointed run
// resumed (after it was killed) giving the uninterrupted run's outputs byte for byte, and the
// search over MPI ranks (mpirun of Debian's Open MPI) giving the outputs of --threads 1 for any
// ranks x threads, refusing a rank of another build, and failing whole when a rank is lost.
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

// Every output of run `b` equals run `a`'s, less timings and process counts.
void expect_same_outputs(const std::string& a, const std::string& b) {
  const fs::path d = work_dir();
  EXPECT_EQ(read_all(d / (a + "-best.json")), read_all(d / (b + "-best.json"))) << a << " vs " << b;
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
