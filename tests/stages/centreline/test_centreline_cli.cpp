// endoproto-centreline and endoproto-compare-centrelines as a user runs them: outputs in every
// encoding read back equal to the library's result, the report parsed, points on the command
// line honoured, and bad input answered by one line naming the file or option, exit code 1 and no
// output left behind. scripts/compare-centrelines is the compare program's wrapper.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/distance_grid_io.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "tests/stages/centreline/analytic_ducts.hpp"
#include "tests/stages/centreline/cli_support.hpp"

namespace endoproto {
namespace {

using testing::ScratchDir;
using testing::Tube;

void write_text(const testing::fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

Tube line_tube(const Eigen::Vector3d& from, double angle, double length, double r) {
  const Eigen::Vector3d d(std::sin(angle), 0.0, std::cos(angle));
  return testing::make_tube([&](double t) -> Eigen::Vector3d { return from + t * d; }, [&](double) { return r; }, 0.0,
                            length);
}

// The Y of test_centreline_phantoms, written as a grid file.
DistanceGrid y_grid() {
  testing::GridSpec s;
  s.size = {96, 40, 112};
  s.centre_mm = {0.0, 0.0, 2.0};
  const double deg = std::numbers::pi / 180.0;
  return testing::make_grid(s, {line_tube({0, 0, -60}, 0.0, 60.0, 2.5), line_tube({0, 0, 0}, -35 * deg, 60.0, 2.0),
                                line_tube({0, 0, 0}, 40 * deg, 60.0, 1.5)});
}

class CentrelineCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(testing::fs::exists(testing::program_path("endoproto-centreline"))) << "endoproto-centreline is not built";
    grid_ = y_grid();
    write_distance_grid(dir_ / "grid.nrrd", grid_);
  }
  testing::RunResult centreline(const std::string& args) { return testing::run_program("endoproto-centreline", args); }

  ScratchDir dir_{"centreline-cli"};
  DistanceGrid grid_;
};

void expect_same(const Centreline& a, const Centreline& b, double tol) {
  ASSERT_EQ(a.branches.size(), b.branches.size());
  for (std::size_t k = 0; k < a.branches.size(); ++k) {
    ASSERT_EQ(a.branches[k].points.size(), b.branches[k].points.size());
    for (std::size_t i = 0; i < a.branches[k].points.size(); ++i) {
      EXPECT_LT((a.branches[k].points[i].position_mm - b.branches[k].points[i].position_mm).norm(), tol);
      EXPECT_NEAR(a.branches[k].points[i].radius_mm, b.branches[k].points[i].radius_mm, tol);
    }
  }
}

TEST_F(CentrelineCli, OutputsInEveryEncodingMatchTheLibrary) {
  CentrelineOptions o;
  o.where = dir_ / "grid.nrrd";
  const CentrelineResult lib = extract_centreline(read_distance_grid(dir_ / "grid.nrrd"), o);
  for (const char* ext : {".vtp", ".csv", ".json"}) {
    const std::string out = dir_ / (std::string("cl") + ext);
    const testing::RunResult r = centreline((dir_ / "grid.nrrd") + " --out " + out);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("3 branches, 1 bifurcations, 2 ends"), std::string::npos) << r.out;
    // Truth: the library's own result; the encodings keep doubles to 1e-9 mm.
    expect_same(read_centreline(out), lib.centreline, 1e-9);
  }
  // Written in RAS, read back (the CSV records its frame) in LPS.
  const testing::RunResult ras = centreline((dir_ / "grid.nrrd") + " --out " + (dir_ / "ras.csv") + " --frame ras");
  ASSERT_EQ(ras.exit_code, 0) << ras.err;
  expect_same(read_centreline(dir_ / "ras.csv"), lib.centreline, 1e-9);
  // 3D Slicer markups: one curve per branch with every point.
  const testing::RunResult mrk = centreline((dir_ / "grid.nrrd") + " --out " + (dir_ / "cl.mrk.json"));
  ASSERT_EQ(mrk.exit_code, 0) << mrk.err;
  const nlohmann::json j = nlohmann::json::parse(testing::read_all(dir_ / "cl.mrk.json"));
  ASSERT_EQ(j["markups"].size(), lib.centreline.branches.size());
  for (std::size_t k = 0; k < lib.centreline.branches.size(); ++k)
    EXPECT_EQ(j["markups"][k]["controlPoints"].size(), lib.centreline.branches[k].points.size());
}

TEST_F(CentrelineCli, ReportHoldsBranchesRadiiAndTimings) {
  const testing::RunResult r = centreline((dir_ / "grid.nrrd") + " --out " + (dir_ / "cl.vtp") + " --report " + (dir_ / "r.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(testing::read_all(dir_ / "r.json"));
  EXPECT_EQ(j["format"], "endoproto-centreline-report");
  EXPECT_EQ(j["counts"]["branches"], 3);
  EXPECT_EQ(j["counts"]["bifurcations"], 1);
  ASSERT_EQ(j["branches"].size(), 3u);
  double total = 0.0;
  for (const auto& b : j["branches"]) {
    EXPECT_GT(b["length_mm"].get<double>(), 0.0);
    EXPECT_LE(b["radius_mm"]["min"].get<double>(), b["radius_mm"]["max"].get<double>());
    EXPECT_GE(b["tortuosity"].get<double>(), 0.0);
    total += b["length_mm"].get<double>();
  }
  EXPECT_NEAR(j["total_length_mm"].get<double>(), total, 1e-9);
  // Truth of the radii: the tubes' 1.5 to 2.5 mm (the junction's sphere may be larger).
  for (const auto& b : j["branches"]) EXPECT_GT(b["radius_mm"]["mean"].get<double>(), 1.4);
  EXPECT_GT(j["timings_s"]["extract_total"].get<double>(), 0.0);
  EXPECT_GE(j["ends"].size(), 3u);
}

// What 3D Slicer and ParaView read: VTK's own XML reader (Debian's python3-vtk9) must find one
// polyline per branch, every point, and the MaximumInscribedSphereRadius array VMTK's tools use.
TEST_F(CentrelineCli, VtpOpensInVtkWithTheVmtkRadiusArray) {
  if (std::system("/usr/bin/python3 -c 'import vtk' > /dev/null 2>&1") != 0) {
    if (std::getenv("CI")) FAIL() << "python3-vtk9 missing under CI";
    GTEST_SKIP() << "no /usr/bin/python3 with vtk";
  }
  ASSERT_EQ(centreline((dir_ / "grid.nrrd") + " --out " + (dir_ / "cl.vtp")).exit_code, 0);
  const std::string py =
      "import json, sys, vtk\n"
      "from vtk.util.numpy_support import vtk_to_numpy\n"
      "r = vtk.vtkXMLPolyDataReader(); r.SetFileName(sys.argv[1]); r.Update(); pd = r.GetOutput()\n"
      "lines = pd.GetLines(); lines.InitTraversal(); ids = vtk.vtkIdList(); counts = []\n"
      "while lines.GetNextCell(ids): counts.append(ids.GetNumberOfIds())\n"
      "a = pd.GetPointData().GetArray('MaximumInscribedSphereRadius')\n"
      "print(json.dumps({'points': pd.GetNumberOfPoints(), 'lines': counts,\n"
      "  'radius': vtk_to_numpy(a).tolist() if a else None}))\n";
  std::ofstream(dir_ / "read.py") << py;
  const std::string cmd = "/usr/bin/python3 " + (dir_ / "read.py") + " " + (dir_ / "cl.vtp") + " > " + (dir_ / "vtk.json");
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const nlohmann::json j = nlohmann::json::parse(testing::read_all(dir_ / "vtk.json"));
  const Centreline c = read_centreline(dir_ / "cl.vtp");
  ASSERT_EQ(j["lines"].size(), c.branches.size());
  std::vector<double> radii;
  for (std::size_t k = 0; k < c.branches.size(); ++k) {
    EXPECT_EQ(j["lines"][k].get<std::size_t>(), c.branches[k].points.size());
    for (const auto& p : c.branches[k].points) radii.push_back(p.radius_mm);
  }
  ASSERT_FALSE(j["radius"].is_null()) << "no MaximumInscribedSphereRadius array";
  // Each branch's points may share its end nodes' points with its neighbours in the file.
  ASSERT_GE(j["radius"].size(), 2u);
  double lo = INFINITY, hi = 0.0;
  for (const auto& r : j["radius"]) {
    lo = std::min(lo, r.get<double>());
    hi = std::max(hi, r.get<double>());
  }
  EXPECT_NEAR(lo, *std::min_element(radii.begin(), radii.end()), 1e-6);
  EXPECT_NEAR(hi, *std::max_element(radii.begin(), radii.end()), 1e-6);
}

TEST_F(CentrelineCli, SourceAndTargetsFromTheCommandLine) {
  const testing::RunResult r = centreline((dir_ / "grid.nrrd") + " --out " + (dir_ / "cl.json") +
                                    " --source 0.1,0,-15 --targets '-8.6,0,12.3;7.7,0,9.2'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Centreline c = read_centreline(dir_ / "cl.json");
  ASSERT_GE(c.source_node(), 0);
  EXPECT_LT((c.nodes[c.source_node()].position_mm - Eigen::Vector3d(0.1, 0, -15)).norm(), 1e-9);
  int ends = 0;
  for (const auto& n : c.nodes)
    if (n.kind == NodeKind::End)
      ends += (n.position_mm - Eigen::Vector3d(-8.6, 0, 12.3)).norm() < 1e-9 ||
              (n.position_mm - Eigen::Vector3d(7.7, 0, 9.2)).norm() < 1e-9;
  EXPECT_EQ(ends, 2);
}

// Points placed in 3D Slicer go straight in: the source from a markups file in RAS and the
// targets from a CSV with a header must give, byte for byte, the centreline of the same points
// typed in LPS. A single-point flag given a file of several is refused naming the count.
TEST_F(CentrelineCli, PointsFromMarkupsAndCsvFilesAsIfTyped) {
  write_text(dir_ / "source.mrk.json",
             "{\"@schema\": \"https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/"
             "Resources/Schema/markups-schema-v1.0.3.json#\", \"markups\": [{\"type\": \"Fiducial\", "
             "\"coordinateSystem\": \"RAS\", \"controlPoints\": [{\"id\": \"1\", \"label\": \"F-1\", "
             "\"position\": [-0.1, -0.0, -15.0], \"positionStatus\": \"defined\"}]}]}");
  write_text(dir_ / "targets.csv", "label,x,y,z\nleft,-8.6,0,12.3\nright,7.7,0,9.2\n");
  const std::string grid = dir_ / "grid.nrrd";
  ASSERT_EQ(centreline(grid + " --out " + (dir_ / "typed.json") + " --source 0.1,0,-15 --targets '-8.6,0,12.3;7.7,0,9.2'")
                .exit_code,
            0);
  const testing::RunResult r = centreline(grid + " --out " + (dir_ / "files.json") + " --source " +
                                          (dir_ / "source.mrk.json") + " --targets " + (dir_ / "targets.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(testing::read_all(dir_ / "files.json"), testing::read_all(dir_ / "typed.json"));

  const testing::RunResult two = centreline(grid + " --out " + (dir_ / "two.json") + " --source " + (dir_ / "targets.csv"));
  EXPECT_EQ(two.exit_code, 1);
  EXPECT_NE(two.err.find("targets.csv: --source: holds 2 points, the option takes one"), std::string::npos) << two.err;
  EXPECT_FALSE(testing::fs::exists(dir_ / "two.json"));
}

TEST_F(CentrelineCli, BadInputExitsWithOneLineAndNoOutput) {
  struct Bad {
    std::string args, expect;
  };
  const std::string out = dir_ / "out.vtp";
  const std::vector<Bad> cases = {
      {(dir_ / "missing.nrrd") + " --out " + out, "missing.nrrd"},
      {(dir_ / "grid.nrrd") + " --out " + out + " --source 9,0,0", "source: point (9.000, 0.000, 0.000) mm is outside the lumen"},
      // The first target lies in the -35 degree branch, the second 9 mm off every axis.
      {(dir_ / "grid.nrrd") + " --out " + out + " --targets '-8.6,0,12.3;0,9,0'",
       "grid.nrrd: targets[1]: point (0.000, 9.000, 0.000) mm is outside the lumen"},
      {(dir_ / "grid.nrrd") + " --out " + out + " --source 1,2", "--source: expected X,Y,Z in mm, got '1,2'"},
      {(dir_ / "grid.nrrd") + " --out " + out + " --source 1,2,x", "--source: expected X,Y,Z"},
      {(dir_ / "grid.nrrd") + " --out " + (dir_ / "out.stl"), "--out:"},
      {(dir_ / "grid.nrrd") + " --out " + out + " --step 0", "--step"},
  };
  for (const Bad& b : cases) {
    const testing::RunResult r = centreline(b.args);
    EXPECT_NE(r.exit_code, 0) << b.args;
    EXPECT_NE(r.err.find(b.expect), std::string::npos) << b.args << " -> " << r.err;
    EXPECT_FALSE(testing::fs::exists(out)) << b.args;
  }
}

TEST_F(CentrelineCli, CompareProgramAndScript) {
  ASSERT_TRUE(testing::fs::exists(testing::program_path("endoproto-compare-centrelines")));
  ASSERT_EQ(centreline((dir_ / "grid.nrrd") + " --out " + (dir_ / "a.vtp")).exit_code, 0);
  ASSERT_EQ(centreline((dir_ / "grid.nrrd") + " --out " + (dir_ / "b.csv") + " --step 0.25").exit_code, 0);
  // The same line at two steps: zero distance, full overlap, same topology.
  const testing::RunResult r = testing::run_program("endoproto-compare-centrelines",
                                      (dir_ / "a.vtp") + " " + (dir_ / "b.csv") + " --json " + (dir_ / "m.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("overlap OV 1.0000"), std::string::npos) << r.out;
  const nlohmann::json j = nlohmann::json::parse(testing::read_all(dir_ / "m.json"));
  EXPECT_LT(j["a_to_b"]["max_mm"].get<double>(), 0.01);
  EXPECT_LT(j["b_to_a"]["max_mm"].get<double>(), 0.01);
  EXPECT_EQ(j["branches"]["a"], 3);
  EXPECT_EQ(j["bifurcations"]["b"], 1);
  // The script finds the program through ENDOPROTO_BIN_DIR and passes the arguments on.
  const std::string script = (testing::fs::path(ENDOPROTO_SOURCE_DIR) / "scripts" / "compare-centrelines").string();
  const std::string cmd = "ENDOPROTO_BIN_DIR=" + std::string(ENDOPROTO_BIN_DIR) + " " + script + " " + (dir_ / "a.vtp") +
                          " " + (dir_ / "b.csv") + " > " + (dir_ / "s.txt") + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_NE(testing::read_all(dir_ / "s.txt").find("overlap OV 1.0000"), std::string::npos);
  // A missing file: exit 1 naming it.
  const testing::RunResult bad = testing::run_program("endoproto-compare-centrelines", (dir_ / "none.vtp") + " " + (dir_ / "a.vtp"));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("none.vtp"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace endoproto
