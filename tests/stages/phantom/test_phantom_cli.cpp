// endoproto-phantom, run as a user runs it: its files read back equal the in-memory phantom, its
// presets run, its help shows defaults and units, and its errors are one line with exit code 2 (usage) or 1 (failure).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include <nlohmann/json.hpp>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "stages/phantom/phantom.hpp"
#include "tests/support/process.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using endoproto::testing::line_count;
using endoproto::testing::read_all;
using endoproto::testing::RunResult;

namespace {

const endoproto::testing::ScratchFolder kScratch("phantom-cli");

fs::path work_dir() { return kScratch.root(); }

RunResult run(const std::string& args) { return endoproto::testing::run_built_program("endoproto-phantom", args); }


}  // namespace

TEST(PhantomCli, WrittenVolumeAndTruthEqualTheInMemoryPhantom) {
  // Truth: make_phantom with the same parameters. MetaImage float32 is lossless (exact voxels);
  // the truth CSV/VTP round trip keeps positions and radii within 1e-6 mm.
  const fs::path d = work_dir();
  const RunResult r = run("--shape y-bifurcation --size 64,56,72 --spacing 0.5,0.6,0.7 --radius 3 --radius2 2.5 "
                    "--radius3 2 --noise 12 --bias 0.15 --seed 9 --out '" + (d / "y.mha").string() +
                    "' --truth '" + (d / "y-truth").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find((d / "y.mha").string()), std::string::npos);
  EXPECT_NE(r.out.find((d / "y-truth.vtp").string()), std::string::npos);
  EXPECT_NE(r.out.find((d / "y-truth.csv").string()), std::string::npos);

  PhantomParams p;
  p.shape = PhantomShape::YBifurcation;
  p.size = {64, 56, 72};
  p.spacing_mm = {0.5, 0.6, 0.7};
  p.radius_mm = 3;
  p.radius2_mm = 2.5;
  p.radius3_mm = 2;
  p.noise_sigma = 12;
  p.bias_amplitude = 0.15;
  p.seed = 9;
  const Phantom ph = make_phantom(p);

  const Volume v = read_volume(d / "y.mha");
  EXPECT_TRUE(v.geometry.same_grid(ph.volume.geometry, 1e-9));
  ASSERT_EQ(v.pixel_type(), PixelType::Float32);
  EXPECT_TRUE(v.as<float>() == ph.volume.as<float>());

  for (const char* ext : {".csv", ".vtp"}) {
    const Centreline c = read_centreline(d / (std::string("y-truth") + ext));
    ASSERT_EQ(c.branches.size(), 3u) << ext;
    for (std::size_t b = 0; b < 3; ++b) {
      ASSERT_EQ(c.branches[b].points.size(), ph.truth.branches[b].points.size()) << ext;
      for (std::size_t i = 0; i < c.branches[b].points.size(); ++i) {
        EXPECT_LT((c.branches[b].points[i].position_mm - ph.truth.branches[b].points[i].position_mm).norm(), 1e-6);
        EXPECT_NEAR(c.branches[b].points[i].radius_mm, ph.truth.branches[b].points[i].radius_mm, 1e-6);
      }
    }
  }
}

TEST(PhantomCli, RasTruthIsTheLpsTruthWithXAndYFlipped) {
  // Truth: (x, y, z)_RAS = (-x, -y, z)_LPS; the CSV records its frame, so read back as RAS file
  // content and compared with the in-memory LPS truth (tolerance 1e-6 mm).
  const fs::path d = work_dir();
  const RunResult r = run("--shape taper --size 40 --radius 3 --radius2 2 --noise 0 --frame ras --out '" +
                    (d / "t.nrrd").string() + "' --truth '" + (d / "t-truth").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = read_all(d / "t-truth.csv");
  EXPECT_NE(csv.find("RAS"), std::string::npos);
  PhantomParams p;
  p.shape = PhantomShape::Taper;
  p.size = {40, 40, 40};
  p.radius_mm = 3;
  p.radius2_mm = 2;
  p.noise_sigma = 0;
  const Phantom ph = make_phantom(p);
  // The reader honours the recorded frame and returns LPS.
  const Centreline c = read_centreline(d / "t-truth.csv");
  ASSERT_EQ(c.branches.size(), 1u);
  const auto& a = c.branches[0].points;
  const auto& b = ph.truth.branches[0].points;
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_LT((a[i].position_mm - b[i].position_mm).norm(), 1e-6);
  // The file itself holds RAS numbers: the first data row's x and y are the negated LPS ones.
  std::istringstream rows(csv);
  std::string line;
  while (std::getline(rows, line) && (line.empty() || line[0] == '#' || line.rfind("branch", 0) == 0)) {}
  std::vector<double> cols;
  std::stringstream ls(line);
  for (std::string cell; std::getline(ls, cell, ',');) cols.push_back(std::stod(cell));
  ASSERT_GE(cols.size(), 5u);
  EXPECT_NEAR(cols[2], -b[0].position_mm.x(), 1e-6);
  EXPECT_NEAR(cols[3], -b[0].position_mm.y(), 1e-6);
  EXPECT_NEAR(cols[4], b[0].position_mm.z(), 1e-6);
}

TEST(PhantomCli, SlicesAreTheUInt16Phantom) {
  // Truth: the uint16 in-memory phantom; 16-bit PNG slices are lossless (exact voxels).
  const fs::path d = work_dir();
  const RunResult r = run("--shape s-tube --size 48,40,44 --radius 2.5 --noise 10 --slices --out '" +
                    (d / "slices").string() + "' --truth '" + (d / "s-truth").string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  PhantomParams p;
  p.shape = PhantomShape::STube;
  p.size = {48, 40, 44};
  p.radius_mm = 2.5;
  p.noise_sigma = 10;
  p.pixel_type = PixelType::UInt16;
  const Phantom ph = make_phantom(p);
  const Volume v = read_slice_stack(d / "slices");
  ASSERT_EQ(v.geometry.size, ph.volume.geometry.size);
  ASSERT_EQ(v.pixel_type(), PixelType::UInt16);
  EXPECT_TRUE(v.as<std::uint16_t>() == ph.volume.as<std::uint16_t>());
}

TEST(PhantomCli, EveryPresetRuns) {
  // Truth: each preset in samples/phantoms gives a volume of the preset's shape class (3 truth
  // branches for the Y presets, 1 otherwise) whose brightest voxels are lumen.
  const fs::path d = work_dir();
  int presets = 0;
  for (const auto& e : fs::directory_iterator(fs::path(ENDOPROTO_SOURCE_DIR) / "samples" / "phantoms")) {
    if (e.path().extension() != ".ini") continue;
    ++presets;
    const std::string name = e.path().stem().string();
    const RunResult r = run("--config '" + e.path().string() + "' --out '" + (d / (name + ".nii.gz")).string() +
                      "' --truth '" + (d / (name + "-truth")).string() + "'");
    ASSERT_EQ(r.exit_code, 0) << name << ": " << r.err;
    const Centreline c = read_centreline(d / (name + "-truth.csv"));
    EXPECT_EQ(c.branches.size(), name.rfind("y-", 0) == 0 ? 3u : 1u) << name;
    const Volume v = read_volume(d / (name + ".nii.gz"));
    EXPECT_GT(v.value_range().max, 800.0) << name;
  }
  EXPECT_GE(presets, 4);
}

TEST(PhantomCli, HelpShowsEveryOptionWithDefaultAndUnit) {
  const RunResult r = run("--help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* s : {"--shape", "--out", "--truth", "--size", "--spacing", "--radius", "--radius2", "--radius3",
                        "--noise", "--bias", "--pv-sigma", "--seed", "--type", "--frame", "--slices", "(mm)",
                        "float32", "lps", "128", "0.5"})
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
}

TEST(PhantomCli, ErrorsAreOneLineNamingTheOptionWithTheContractsExitCode) {
  // The shared contract: an illegal flag value is a usage error (2); parameters that parse but
  // that the phantom cannot honour are a failure (1).
  const fs::path d = work_dir();
  const std::string outs = " --out '" + (d / "e.mha").string() + "' --truth '" + (d / "e").string() + "'";
  struct Case { std::string args, needle; int code; };
  for (const Case& c : {Case{"--shape banana" + outs, "--shape", 2}, Case{"--shape helix --size 10,20" + outs, "--size", 2},
                        Case{"--shape helix --radius -2" + outs, "radius", 1}, Case{"--shape helix", "--out", 2},
                        Case{"--shape taper --type int8" + outs, "--type", 2},
                        Case{"--shape taper --slices --type float32" + outs, "--slices", 2},
                        Case{"--shape taper --frame xyz" + outs, "--frame", 2},
                        Case{"--shape helix --spacing 0.5,abc,1" + outs, "--spacing", 2}}) {
    const RunResult r = run(c.args);
    EXPECT_EQ(r.exit_code, c.code) << c.args;
    EXPECT_EQ(line_count(r.err), 1) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.args << "\n" << r.err;
  }
  EXPECT_FALSE(fs::exists(d / "e.mha"));
}

TEST(PhantomCli, LogJsonRecordsStartOutputsAndEnd) {
  // Truth: the shared contract in stages/common/cli_main.hpp - one JSON object per line, a start
  // event with the argv, an output event per file written, an end event with the exit code.
  const fs::path d = work_dir();
  const fs::path log = d / "events.jsonl";
  const RunResult ok = run("--shape taper --size 32 --out '" + (d / "t.mha").string() + "' --truth '" +
                        (d / "t").string() + "' --log-json '" + log.string() + "'");
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  const RunResult bad = run("--shape helix --size 16 --out '" + (d / "h.mha").string() + "' --truth '" +
                         (d / "h").string() + "' --log-json '" + log.string() + "'");
  ASSERT_EQ(bad.exit_code, 1);
  std::ifstream in(log);
  std::vector<nlohmann::json> events;
  for (std::string line; std::getline(in, line);) events.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(events.size(), 7u);  // start, 3 outputs, end; start, end
  EXPECT_EQ(events[0]["event"], "start");
  EXPECT_EQ(events[0]["program"], "endoproto-phantom");
  EXPECT_EQ(events[0]["argv"].back(), log.string());
  for (int i = 1; i <= 3; ++i) EXPECT_EQ(events[std::size_t(i)]["event"], "output");
  EXPECT_EQ(events[1]["path"], (d / "t.mha").string());
  EXPECT_EQ(events[4]["event"], "end");
  EXPECT_EQ(events[4]["exit_code"], 0);
  EXPECT_EQ(events[5]["event"], "start");
  EXPECT_EQ(events[6]["exit_code"], 1);
  EXPECT_NE(events[6]["error"].get<std::string>().find("radius"), std::string::npos);
}
