// endoproto-optimise --cases: one design for several ducts. On three analytic phantoms (a
// straight duct, a 3D S-curve, a helix), level 1 with --aggregate worst finds a design that
// reaches every target, its report beside each case's own optimum (the same search on the case
// alone); the report's aggregate is the mean or the worst of its per-case figures; the outputs are
// byte-identical for --threads 1 and 2; a bad CASES.json is one line naming file and field.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "formats/centreline_io/centreline_io.hpp"
#include "tests/stages/optimise/optimise_fixtures.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using endoproto::testing::read_all;
using endoproto::testing::RunResult;

namespace {

const endoproto::testing::ScratchFolder kScratch("optimise-cohort");

fs::path dir() { return kScratch.root(); }

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

RunResult run(const std::string& args) { return endoproto::testing::run_built_program("endoproto-optimise", args); }

const char* const kCases[] = {"straight", "s-curve", "helix"};

// The three phantom ducts as centreline files, once, and their CASES.json (targets: the ends).
fs::path cases_file() {
  static const fs::path path = [] {
    const Trajectory ducts[] = {straight_trajectory(100.0), s_curve_trajectory(30.0, 20.0),
                                helix_trajectory(25.0, 80.0, 0.75, 10.0)};
    nlohmann::json list = nlohmann::json::array();
    for (int c = 0; c < 3; ++c) {
      const fs::path cl = dir() / (std::string(kCases[c]) + ".csv");
      write_centreline(cl, endoproto::testing::centreline_from({ducts[c].points_mm}));
      list.push_back({{"name", kCases[c]}, {"centreline", cl.filename().string()}});
    }
    const fs::path p = dir() / "cases.json";
    write_text(p, nlohmann::json{{"cases", list}}.dump(2));
    return p;
  }();
  return path;
}

const std::string kSearch = " --level 1 --population 40 --generations 25 --seed 5 --max-links 30";

std::string outputs(const std::string& prefix) {
  return " --out '" + (dir() / (prefix + "-best.json")).string() + "' --history '" +
         (dir() / (prefix + "-history.csv")).string() + "' --report '" + (dir() / (prefix + "-report.json")).string() +
         "'";
}

nlohmann::json report(const std::string& prefix) { return nlohmann::json::parse(read_all(dir() / (prefix + "-report.json"))); }

// The cohort's run, once per aggregate and --init (on two threads).
const nlohmann::json& cohort_report(const std::string& aggregate, const std::string& init = "") {
  static std::map<std::string, nlohmann::json> done;
  const std::string prefix = aggregate + (init.empty() ? "" : "-from-" + init);
  if (!done.count(prefix)) {
    const std::string init_flag = init.empty() ? "" : " --init '" + (dir() / (init + "-best.json")).string() + "'";
    const RunResult r = run("--cases '" + cases_file().string() + "' --aggregate " + aggregate + kSearch +
                            " --threads 2" + init_flag + outputs(prefix));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    done[prefix] = report(prefix);
  }
  return done[prefix];
}

}  // namespace

TEST(OptimiseCohortCli, WorstReachesEveryTargetBesideEachCaseOwnOptimum) {
  const nlohmann::json& j = cohort_report("worst");
  ASSERT_EQ(j["cases"].size(), 3u);
  EXPECT_EQ(j["aggregate"], "worst");
  EXPECT_TRUE(j["best"]["reached_every_target"]);
  double worst = 1e300;
  for (int c = 0; c < 3; ++c) {
    const nlohmann::json& k = j["cases"][c];
    EXPECT_EQ(k["name"], kCases[c]);
    EXPECT_GE(k["reached_index"], k["target_index"]) << kCases[c];
    worst = std::min(worst, k["score"].get<double>());
    EXPECT_DOUBLE_EQ(k["score"].get<double>(), k["f"].get<double>() / k["target_index"].get<double>());
    // The case alone, the same search: its own optimum. The cohort's design serves all three, so
    // on each case it may score below the case's own optimum, never far above it (the search is
    // not exhaustive: 2 % of slack where the cohort's search happens to find a better design).
    const std::string alone = std::string("alone-") + kCases[c];
    const RunResult r = run("--centreline '" + (dir() / (std::string(kCases[c]) + ".csv")).string() + "'" + kSearch +
                            " --threads 2" + outputs(alone));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json own = report(alone);
    EXPECT_TRUE(own["best"]["reached_target"]) << kCases[c];
    EXPECT_LE(k["f"].get<double>(), own["best"]["f"].get<double>() * 1.02) << kCases[c];
    std::printf("  %-8s cohort design f %.4g (max distance %.3g mm), own optimum f %.4g (%d links, %.3g mm)\n",
                kCases[c], k["f"].get<double>(), k["max_distance_mm"].get<double>(), own["best"]["f"].get<double>(),
                own["best"]["n_links"].get<int>(), own["best"]["max_distance_mm"].get<double>());
  }
  // Truth of the aggregate: the worst of the cases' scores, and the spread's minimum.
  EXPECT_DOUBLE_EQ(j["best"]["score"].get<double>(), worst);
  EXPECT_DOUBLE_EQ(j["spread"]["score"]["min"].get<double>(), worst);
}

TEST(OptimiseCohortCli, MeanAndWorstScoreWhatTheySay) {
  const nlohmann::json& mean = cohort_report("mean");
  const nlohmann::json& worst = cohort_report("worst");
  double sum = 0.0;
  for (const auto& k : mean["cases"]) sum += k["score"].get<double>();
  EXPECT_NEAR(mean["best"]["score"].get<double>(), sum / 3.0, 1e-12 * sum);
  EXPECT_DOUBLE_EQ(mean["spread"]["score"]["mean"].get<double>(), mean["best"]["score"].get<double>());
  // Each aggregate is what its search maximises: started from the other search's best design
  // (--init: the design is in the initial population, and the elites keep the best), a search
  // ends at least as good by its own measure as that design, and the two differ.
  const auto at = [](const nlohmann::json& j, const char* what) { return j["spread"]["score"][what].get<double>(); };
  const nlohmann::json& worst_from_mean = cohort_report("worst", "mean");
  const nlohmann::json& mean_from_worst = cohort_report("mean", "worst");
  EXPECT_GE(at(worst_from_mean, "min"), at(mean, "min"));
  EXPECT_GE(at(mean_from_worst, "mean"), at(worst, "mean"));
  // At this seed the fresh searches part: the worst search's design serves the hardest case
  // better, the mean search's the cases on average.
  EXPECT_GT(at(worst, "min"), at(mean, "min"));
  EXPECT_GT(at(mean, "mean"), at(worst, "mean"));
  EXPECT_NE(worst["best"]["link_lengths_mm"], mean["best"]["link_lengths_mm"]);
  std::printf("  mean search: cases' mean score %.5g, worst %.5g; worst search: mean %.5g, worst %.5g\n",
              at(mean, "mean"), at(mean, "min"), at(worst, "mean"), at(worst, "min"));
}

TEST(OptimiseCohortCli, OneAndTwoThreadsGiveByteIdenticalOutputs) {
  cohort_report("mean");
  const RunResult r = run("--cases '" + cases_file().string() + "' --aggregate mean" + kSearch + " --threads 1" +
                          outputs("mean-t1"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_all(dir() / "mean-t1-best.json"), read_all(dir() / "mean-best.json"));
  // The history less its wall-time column, the report less timings, rates and threads.
  const auto strip_history = [](std::string text) {
    std::string out;
    std::size_t start = 0;
    while (start < text.size()) {
      const std::size_t end = text.find('\n', start);
      const std::string line = text.substr(start, end - start);
      out += line.substr(0, line.rfind(',')) + "\n";
      start = end == std::string::npos ? text.size() : end + 1;
    }
    return out;
  };
  EXPECT_EQ(strip_history(read_all(dir() / "mean-t1-history.csv")), strip_history(read_all(dir() / "mean-history.csv")));
  nlohmann::json a = report("mean-t1"), b = report("mean");
  for (nlohmann::json* j : {&a, &b})
    for (const char* key : {"wall_time_s", "evaluations_per_s", "cpu_time_s", "threads"}) j->erase(key);
  EXPECT_EQ(a.dump(), b.dump());
}

// The units of work (a design on a case) spread over 3 ranks of 2 threads: the outputs of one
// thread, less timings, rates, threads and ranks.
TEST(OptimiseCohortCli, MpiRanksGiveTheOutputsOfOneThread) {
  if (!endoproto::testing::have_mpirun()) GTEST_SKIP() << "no /usr/bin/mpirun (scripts/install-deps installs openmpi-bin)";
  const std::string args = " --cases '" + cases_file().string() + "' --aggregate worst" + kSearch;
  const RunResult one = run(args + " --threads 1" + outputs("worst-t1"));
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const RunResult three = endoproto::testing::run_shell(
      endoproto::testing::mpirun("-np 3") + "'" + endoproto::testing::program_path("endoproto-optimise").string() + "'" +
      args + " --threads 2" + outputs("worst-np3"));
  ASSERT_EQ(three.exit_code, 0) << three.err;
  EXPECT_EQ(read_all(dir() / "worst-np3-best.json"), read_all(dir() / "worst-t1-best.json"));
  nlohmann::json a = report("worst-np3"), b = report("worst-t1");
  EXPECT_EQ(a["ranks"], 3);
  for (nlohmann::json* j : {&a, &b})
    for (const char* key : {"wall_time_s", "evaluations_per_s", "cpu_time_s", "threads", "ranks"}) j->erase(key);
  EXPECT_EQ(a.dump(), b.dump());
}

TEST(OptimiseCohortCli, BadCasesFileIsOneLineNamingTheFieldAndWritesNothing) {
  const fs::path cl = cases_file().parent_path() / "straight.csv";
  struct Bad {
    std::string json, field;
  };
  const Bad bad[] = {
      {R"({"cases": []})", "cases: empty list"},
      {R"({"cases": [{"centreline": "straight.csv", "colour": 1}]})", "cases[0].colour: unknown key"},
      {R"({"cases": [{"centreline": "missing.csv"}]})", "cases[0].centreline"},
      {R"({"cases": [{"name": "a", "centreline": "straight.csv"}, {"name": "a", "centreline": "straight.csv"}]})",
       "cases[1].name: duplicate"},
      {R"({"cases": [{"name": "a"}]})", "cases[0].centreline: missing"},
      {R"({"cases": [{"centreline": "straight.csv", "target": [1, 2]}]})", "cases[0].target"},
      {R"({"cases": [{"centreline": "straight.csv", "grid": "straight.csv"}]})", "cases[0].grid"},
      {R"({"cases": [{"centreline": "straight.csv", "duct_motion": "straight.csv"}]})", "cases[0].duct_motion"},
      {R"({"cases": [{"centreline": "straight.csv", "duct_motion": "missing.json"}]})", "cases[0].duct_motion: file"},
      {R"({"case": []})", "case: unknown key"},
      {R"({"cases": [)", "bad.json"}};
  for (const Bad& b : bad) {
    write_text(dir() / "bad.json", b.json);
    const RunResult r = run("--cases '" + (dir() / "bad.json").string() + "'" + kSearch + outputs("bad"));
    EXPECT_EQ(r.exit_code, 1) << b.json;
    EXPECT_NE(r.err.find(b.field), std::string::npos) << b.json << "\n" << r.err;
    EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(dir() / "bad-best.json") || fs::exists(dir() / "bad-report.json")) << b.json;
  }
  // Usage errors (exit 2): --cases with a single case's inputs, or beyond level 1.
  for (const std::string& extra : {" --centreline '" + cl.string() + "'", std::string(" --target-branch 0"),
                                  std::string(" --target 1,2,3")}) {
    const RunResult r = run("--cases '" + cases_file().string() + "'" + kSearch + extra + outputs("bad"));
    EXPECT_EQ(r.exit_code, 2) << extra << "\n" << r.err;
  }
  const RunResult none = run(kSearch + outputs("bad"));
  EXPECT_EQ(none.exit_code, 2) << none.err;
  EXPECT_NE(none.err.find("--centreline"), std::string::npos) << none.err;
  EXPECT_FALSE(fs::exists(dir() / "bad-best.json"));
}

TEST(OptimiseCohortCli, MemoryEstimateCountsTheCases) {
  // The cases' figures are part of each individual: 4 x 10^5 of them with 3 cases' figures need
  // more than 200 MiB, refused before the population is made.
  const RunResult r = run("--cases '" + cases_file().string() + "' --level 1 --population 400000 --generations 1 "
                          "--max-memory-mb 200" + outputs("mem"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("beyond the memory budget of 200 MiB"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir() / "mem-best.json"));
}
