// Determinism: every program, run twice on the same inputs and seed, writes byte-identical
// outputs; the optimiser also with 1 and 2 threads, and the stages with a --threads option with
// 1 and 2 threads as well (their parallel sums are ordered, so the thread count must not show).
// Truth: the first run's bytes. Inputs are small (a 40-voxel S-tube) so that each run takes
// about a second.
#include <gtest/gtest.h>

#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/hardening/process.hpp"

using namespace endoproto::hardening;

namespace {

// The chain every later stage reads: phantom -> devoxelise -> centreline, and a short design
// (4 links of 6 mm) that the 40 mm duct holds.
const Made& chain() {
  static const Made made =
      make_once("determinism-inputs", {"phantom", "devoxelise", "centreline"}, [](const fs::path& d) -> std::string {
        const auto a = run({program("phantom"), "--shape", "s-tube", "--size", "40", "--spacing", "1", "--radius", "4",
                            "--out", d / "scan.mha", "--truth", d / "truth", "--seed", "3", "--quiet"});
        if (a.exit_code != 0) return "phantom: " + describe(a);
        const auto b = run({program("devoxelise"), d / "scan.mha", "--mesh", d / "mesh.vtp", "--grid", d / "grid.nrrd",
                            "--quiet"});
        if (b.exit_code != 0) return "devoxelise: " + describe(b);
        const auto c = run({program("centreline"), d / "grid.nrrd", "--mesh", d / "mesh.vtp", "--out",
                            d / "centreline.vtp"});
        if (c.exit_code != 0) return "centreline: " + describe(c);
        // The design file as a user edits it: the sample's JSON with fewer links.
        nlohmann::json design = nlohmann::json::parse(
            read_all(fs::path(ENDOPROTO_SOURCE_DIR) / "samples" / "designs" / "default.json"));
        design["links"]["lengths_mm"] = std::vector<double>(4, 6.0);
        design["name"] = "determinism-4-links";
        std::ofstream(d / "design.json") << design.dump(2) << "\n";
        return {};
      });
  return made;
}

std::string in(const std::string& name) { return (chain().dir / name).string(); }

// Runs `argv_for(out)` into two fresh folders and expects the same files with the same bytes.
// `variants` give the arguments that may differ between the runs (e.g. --threads 1 / 2): run i
// uses variants[i % size].
// What a file holds besides the computation's results (timings): removed before comparing.
using Normalise = std::function<std::string(const std::string& name, const std::string& bytes)>;

// Drops the CSV column named `column` (a wall-clock time) from every line.
std::string without_csv_column(const std::string& text, const std::string& column) {
  std::istringstream in(text);
  std::string line, out;
  int drop = -1;
  for (bool header = true; std::getline(in, line); header = false) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
    if (header)
      for (size_t i = 0; i < cells.size(); ++i)
        if (cells[i] == column) drop = static_cast<int>(i);
    for (size_t i = 0; i < cells.size(); ++i)
      if (static_cast<int>(i) != drop) out += cells[i] + ",";
    out += "\n";
  }
  return out;
}

void expect_identical_runs(const std::string& label, const std::vector<std::vector<std::string>>& variants,
                           const std::function<std::vector<std::string>(const fs::path& out)>& argv_for, int runs = 2,
                           const Normalise& normalise = {}) {
  TempDir t("determinism-" + label);
  std::map<std::string, std::string> first;
  for (int i = 0; i < runs; ++i) {
    const fs::path out = t / ("run" + std::to_string(i));
    fs::create_directories(out);
    std::vector<std::string> argv = argv_for(out);
    const auto& extra = variants[static_cast<size_t>(i) % variants.size()];
    argv.insert(argv.end(), extra.begin(), extra.end());
    const auto r = run(argv);
    ASSERT_EQ(r.exit_code, 0) << label << " run " << i << ": " << describe(r);
    auto files = snapshot(out);
    if (normalise)
      for (auto& [name, bytes] : files) bytes = normalise(name, bytes);
    ASSERT_FALSE(files.empty()) << label << " wrote nothing";
    if (i == 0) {
      first = files;
      continue;
    }
    std::string variant;
    for (const auto& a : extra) variant += " " + a;
    ASSERT_EQ(files.size(), first.size()) << label << " run " << i << variant << " wrote other files";
    for (const auto& [name, bytes] : first) {
      const auto it = files.find(name);
      ASSERT_NE(it, files.end()) << name;
      size_t at = 0;
      while (at < bytes.size() && at < it->second.size() && bytes[at] == it->second[at]) ++at;
      EXPECT_TRUE(it->second == bytes) << label << " run " << i << variant << ": " << name << " differs from run 0 at byte "
                                       << at << " (" << it->second.size() << " vs " << bytes.size() << " bytes)";
    }
  }
}

class Determinism : public ::testing::Test {
 protected:
  void SetUp() override {
    if (chain().missing_program) GTEST_SKIP() << chain().error;
    ASSERT_TRUE(chain().ok) << chain().error;
  }
};

TEST_F(Determinism, Phantom) {
  ENDOPROTO_REQUIRE_PROGRAM(exe, "phantom");
  for (const char* shape : {"s-tube", "y-bifurcation"}) {
    expect_identical_runs(std::string("phantom-") + shape, {{"--threads", "1"}, {"--threads", "2"}}, [&](const fs::path& o) {
      return std::vector<std::string>{exe, "--shape", shape, "--size", "40", "--spacing", "1", "--noise-model",
                                      "rician", "--seed", "11",
                                      "--out", o / "scan.nii.gz", "--truth", o / "truth", "--quiet"};
    }, 3);
  }
}

TEST_F(Determinism, Convert) {
  ENDOPROTO_REQUIRE_PROGRAM(exe, "convert");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"scan.mha", "scan.nrrd"}, {"scan.mha", "scan.nii.gz"}, {"mesh.vtp", "mesh.stl"},
      {"mesh.vtp", "mesh.ply"},  {"centreline.vtp", "centreline.json"}, {"centreline.vtp", "centreline.csv"}};
  // Not a structured binding: clang 14 (the sanitizer build) cannot capture one in a lambda.
  for (const auto& c : cases) {
    const std::string& from = c.first;
    const std::string& to = c.second;
    expect_identical_runs("convert-" + to, {{}}, [&](const fs::path& o) {
      return std::vector<std::string>{exe, in(from), o / to, "--quiet"};
    });
  }
}

TEST_F(Determinism, Devoxelise) {
  ENDOPROTO_REQUIRE_PROGRAM(exe, "devoxelise");
  expect_identical_runs("devoxelise", {{"--threads", "1"}, {"--threads", "2"}}, [&](const fs::path& o) {
    return std::vector<std::string>{exe, in("scan.mha"), "--mesh", o / "mesh.vtp", "--grid", o / "grid.nrrd",
                                    "--mask", o / "mask.nrrd", "--cleanup", "--quiet"};
  }, 3);
}

TEST_F(Determinism, Centreline) {
  ENDOPROTO_REQUIRE_PROGRAM(exe, "centreline");
  expect_identical_runs("centreline", {{"--threads", "1"}, {"--threads", "2"}}, [&](const fs::path& o) {
    return std::vector<std::string>{exe, in("grid.nrrd"), "--mesh", in("mesh.vtp"), "--out", o / "centreline.vtp"};
  }, 3);
}

TEST_F(Determinism, Simulate) {
  ENDOPROTO_REQUIRE_PROGRAM(exe, "simulate");
  expect_identical_runs("simulate", {{}}, [&](const fs::path& o) {
    return std::vector<std::string>{exe, "--grid", in("grid.nrrd"), "--centreline", in("centreline.vtp"), "--design",
                                    in("design.json"), "--duration", "0.4", "--seed", "5", "--out",
                                    o / "trajectory.csv", "--quiet"};
  });
}

TEST_F(Determinism, OptimiseWithOneAndTwoThreads) {
  ENDOPROTO_REQUIRE_PROGRAM(exe, "optimise");
  expect_identical_runs("optimise", {{"--threads", "1"}, {"--threads", "2"}}, [&](const fs::path& o) {
    return std::vector<std::string>{exe, "--level", "1", "--centreline", in("centreline.vtp"), "--population", "12",
                                    "--generations", "4", "--seed", "9", "--out", o / "best.json", "--history",
                                    o / "history.csv", "--population-out", o / "population.json"};
  }, 4, [](const std::string& name, const std::string& bytes) {
    // The history's wall_time_s column is a measurement of the run, not a result.
    return name == "history.csv" ? without_csv_column(bytes, "wall_time_s") : bytes;
  });
}

TEST_F(Determinism, Render) {
  ENDOPROTO_REQUIRE_PROGRAM(exe, "render");
  expect_identical_runs("render", {{"--threads", "1"}, {"--threads", "2"}}, [&](const fs::path& o) {
    return std::vector<std::string>{exe, "--mesh", in("mesh.vtp"), "--centreline", in("centreline.vtp"), "--out",
                                    o / "frames", "--size", "64x48", "--step", "4", "--quiet"};
  }, 3);
}

}  // namespace
