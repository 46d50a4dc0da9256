// endoproto-devoxelise as a user runs it: outputs read back through the formats, the report
// parsed, and every kind of bad input answered by one line naming the file and the field, exit
// code 1, and no output (nor temporary) left in the folder.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "devoxelise_test_support.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "stages/devoxelise/mesh_measures.hpp"
#include "tests/support/process.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using namespace devox_test;
using endoproto::testing::RunResult;

namespace {

const fs::path kExe = fs::path(ENDOPROTO_BIN_DIR) / "endoproto-devoxelise";

class DevoxeliseCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kExe)) << kExe << " is not built";
    dir_ = fs::temp_directory_path() /
           ("devoxelise-cli-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunResult run(const std::string& args) const { return endoproto::testing::run_program("endoproto-devoxelise", args); }

  // Files in the folder other than the inputs the test wrote.
  std::vector<std::string> leftovers(const std::set<std::string>& inputs) const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir_))
      if (!inputs.count(e.path().filename().string())) out.push_back(e.path().filename().string());
    return out;
  }

  // A 0.5 mm level-set sphere of radius 3 mm in a 20^3 volume.
  fs::path write_sphere(const std::string& name, double radius = 3.0, const Vector3d& offset = Vector3d(0, 0, 0)) const {
    const ImageGeometry g = make_geometry(20, 20, 20, Vector3d(0.5, 0.5, 0.5));
    const Vector3d c = Vector3d(4.77, 4.61, 4.83) + offset;
    Intensity in;
    in.level_set = true;
    const Volume v = make_phantom(g, [c, radius](const Vector3d& p) { return sphere_sdf(p, c, radius); }, in);
    const fs::path p = dir_ / name;
    write_volume(p, v);
    return p;
  }

  void expect_clean_failure(const std::string& args, const std::string& file, const std::string& field,
                            const std::set<std::string>& inputs) {
    const RunResult r = run(args);
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(field), std::string::npos) << r.err;
    EXPECT_TRUE(leftovers(inputs).empty()) << args << " left " << leftovers(inputs).size() << " file(s)";
  }

  fs::path dir_;
};

}  // namespace

TEST_F(DevoxeliseCli, WritesMeshGridMaskAndReportThatReadBack) {
  const fs::path in = write_sphere("sphere.mha");
  const fs::path d = dir_;
  const RunResult r = run(in.string() + " --inside below --iso 0 --mesh " + (d / "s.vtp").string() + " --grid " +
                    (d / "s.nrrd").string() + " --mask " + (d / "m.nrrd").string() + " --report " +
                    (d / "r.json").string() + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(leftovers({"sphere.mha"}).size(), 4u);  // no temporaries

  const SurfaceMesh mesh = read_mesh(d / "s.vtp");
  EXPECT_TRUE(measure_mesh(mesh).closed_manifold());
  const DistanceGrid grid = read_distance_grid(d / "s.nrrd");
  // Truth: 1.6 mm from the sphere's centre lies 1.4 mm inside the wall, 4 mm from it 1 mm
  // outside (away from the centre, where the distance's cone tip defeats any interpolation).
  const Vector3d c(4.77, 4.61, 4.83);
  EXPECT_NEAR(grid.distance(c + Vector3d(0, 0, 1.6)), -1.4, 0.05);
  EXPECT_NEAR(grid.distance(c + Vector3d(0, 0, 4.0)), 1.0, 0.05);
  const Volume mask = read_volume(d / "m.nrrd");
  EXPECT_EQ(mask.pixel_type(), PixelType::UInt8);

  std::ifstream f(d / "r.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["mesh"]["boundary_edges"], 0);
  EXPECT_EQ(j["mesh"]["components"], 1);
  EXPECT_EQ(j["mesh"]["faces"].get<std::int64_t>(), static_cast<std::int64_t>(mesh.faces.size()));
  // 4/3 pi 3^3 = 113.1 mm^3, the voxel count's estimate within 5 %.
  EXPECT_NEAR(j["lumen_volume_mm3"].get<double>(), 113.1, 0.05 * 113.1);
  EXPECT_TRUE(j["timings_s"].contains("isosurface"));
  EXPECT_TRUE(j["timings_s"].contains("distance"));
}

TEST_F(DevoxeliseCli, BadInputFailsWithOneLineAndNoOutput) {
  const fs::path sphere = write_sphere("sphere.mha");
  const std::string outs = " --mesh " + (dir_ / "o.vtp").string() + " --grid " + (dir_ / "o.nrrd").string() +
                           " --mask " + (dir_ / "o-mask.nrrd").string() + " --report " + (dir_ / "o.json").string();
  std::set<std::string> inputs{"sphere.mha"};

  // An iso value outside the data range.
  expect_clean_failure(sphere.string() + " --inside below --iso 5000" + outs, "sphere.mha", "iso", inputs);
  // An empty segmentation: nothing is below the data's minimum.
  {
    const ImageGeometry g = make_geometry(6, 6, 6, Vector3d(0.5, 0.5, 0.5));
    Volume v = make_volume(g, PixelType::Float32);
    for (size_t n = 0; n < v.as<float>().size(); ++n) v.as<float>()[n] = 1.0f + static_cast<float>(n % 7);
    write_volume(dir_ / "flat.mha", v);
    inputs.insert("flat.mha");
    expect_clean_failure((dir_ / "flat.mha").string() + " --inside below --iso 1" + outs, "flat.mha", "iso", inputs);
  }
  // A duct touching no voxel: a level-set tube of radius 0.1 mm between the voxel centres.
  {
    const ImageGeometry g = make_geometry(10, 10, 10, Vector3d(0.5, 0.5, 0.5));
    Intensity in;
    in.level_set = true;
    const Volume v = make_phantom(
        g, [](const Vector3d& p) { return tube_sdf(p, Vector3d(2.25, 2.25, 0), Vector3d(0, 0, 1), 0.1); }, in);
    write_volume(dir_ / "thin.mha", v);
    inputs.insert("thin.mha");
    expect_clean_failure((dir_ / "thin.mha").string() + " --inside below --iso 0" + outs, "thin.mha", "iso", inputs);
  }
  // A seed outside the volume, and one in the background.
  expect_clean_failure(sphere.string() + " --inside below --iso 0 --seed 100,0,0" + outs, "sphere.mha", "seed", inputs);
  expect_clean_failure(sphere.string() + " --inside below --iso 0 --seed 0.2,0.2,0.2" + outs, "sphere.mha", "seed",
                       inputs);
  // A volume with a NaN.
  {
    Volume v = read_volume(sphere);
    v.as<float>()[123] = std::nanf("");
    write_volume(dir_ / "nan.mha", v);
    inputs.insert("nan.mha");
    expect_clean_failure((dir_ / "nan.mha").string() + " --inside below --iso 0" + outs, "nan.mha", "voxels", inputs);
  }
  // A missing input, an unsupported output encoding, a band narrower than a voxel.
  expect_clean_failure((dir_ / "missing.mha").string() + " --iso 0" + outs, "missing.mha", "", inputs);
  expect_clean_failure(sphere.string() + " --iso 0 --mesh " + (dir_ / "o.xyz").string() + " --grid " +
                           (dir_ / "o.nrrd").string(),
                       "o.xyz", "--mesh", inputs);
  expect_clean_failure(sphere.string() + " --inside below --iso 0 --band 0.1" + outs, "sphere.mha", "band", inputs);
  // A write that fails after others succeeded (the mask's folder does not exist): the mesh and
  // grid already written to temporaries are removed too.
  expect_clean_failure(sphere.string() + " --inside below --iso 0 --mesh " + (dir_ / "o.vtp").string() + " --grid " +
                           (dir_ / "o.nrrd").string() + " --mask " + (dir_ / "no" / "such" / "m.nrrd").string(),
                       "m.nrrd", "", inputs);
}

// --seeds: a bright tube (radius 2 mm along z, 0.5 mm voxels, noise), segmented between two points
// on its axis; the report records the method, the seeds, the intensity model and the lumen. Bad
// seeds (outside the scan, in the background, too few) fail as every bad input does; --seeds with
// --iso is a usage error (exit 2).
TEST_F(DevoxeliseCli, SeedsSegmentTheDuctAndBadSeedsFailCleanly) {
  const ImageGeometry g = make_geometry(24, 24, 40, Vector3d(0.5, 0.5, 0.5));
  Intensity in;
  in.noise_sigma = 30.0;
  const Vector3d c(5.8, 5.7, 0.0);
  const Volume v = make_phantom(g, [c](const Vector3d& p) { return tube_sdf(p, c, Vector3d(0, 0, 1), 2.0); }, in);
  write_volume(dir_ / "tube.mha", v);
  const std::set<std::string> inputs{"tube.mha"};
  const std::string tube = (dir_ / "tube.mha").string();
  const std::string outs = " --mesh " + (dir_ / "o.vtp").string() + " --grid " + (dir_ / "o.nrrd").string() +
                           " --report " + (dir_ / "o.json").string() + " --threads 2";

  const RunResult ok = run(tube + " --seeds '5.8,5.7,4;5.8,5.7,15'" + outs);
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  {
    std::ifstream f(dir_ / "o.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    EXPECT_EQ(j["lumen"]["method"], "seeded");
    EXPECT_EQ(j["lumen"]["genus"], 0);
    EXPECT_EQ(j["lumen"]["components"], 1);
    EXPECT_EQ(j["seeded"]["seeds_mm"].size(), 2u);
    // The lumen's level (90th percentile, lightly smoothed) and the background: the phantom's.
    EXPECT_NEAR(j["seeded"]["intensity_model"]["seeds"][0]["peak"].get<double>(), 1000.0, 60.0);
    EXPECT_NEAR(j["seeded"]["intensity_model"]["seeds"][0]["background"].get<double>(), 100.0, 10.0);
    // Between the seeds and a 2 mm half ball beyond each: pi 2^2 (11 + 4 / 3 x 2) mm^3 = 172 mm^3,
    // within 15 % (voxels of 0.5 mm on a 2 mm radius).
    EXPECT_NEAR(j["lumen"]["volume_mm3"].get<double>(), 172.0, 0.15 * 172.0);
  }
  for (const char* f : {"o.vtp", "o.nrrd", "o.json"}) fs::remove(dir_ / f);

  expect_clean_failure(tube + " --seeds '5.8,5.7,4;5.8,5.7,150'" + outs, "tube.mha", "seeds[1]", inputs);
  expect_clean_failure(tube + " --seeds '5.8,5.7,4;1,1,15'" + outs, "tube.mha", "seeds[1]", inputs);
  expect_clean_failure(tube + " --seeds '5.8,5.7,4'" + outs, "tube.mha", "--seeds", inputs);
  expect_clean_failure(tube + " --seeds '5.8,5.7,4;5.8,5.7,15' --window 900,100" + outs, "tube.mha", "window", inputs);
  const RunResult usage = run(tube + " --seeds '5.8,5.7,4;5.8,5.7,15' --iso 500" + outs);
  EXPECT_EQ(usage.exit_code, 2) << usage.err;
  EXPECT_TRUE(leftovers(inputs).empty());
}

namespace {

// A closed model: a 16 x 8 latitude-longitude sphere of radius r about c (mm),
// counter-clockwise from outside.
SurfaceMesh uv_sphere(const Vector3d& c, double r) {
  SurfaceMesh m;
  const int S = 16, R = 8;
  m.vertices.push_back(c + Vector3d(0, 0, r));
  for (int k = 1; k < R; ++k)
    for (int s = 0; s < S; ++s) {
      const double th = M_PI * k / R, ph = 2 * M_PI * s / S;
      m.vertices.push_back(c + r * Vector3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
    }
  m.vertices.push_back(c - Vector3d(0, 0, r));
  const int south = static_cast<int>(m.vertices.size()) - 1;
  for (int s = 0; s < S; ++s) {
    m.faces.push_back({0, 1 + s, 1 + (s + 1) % S});
    m.faces.push_back({south, 1 + (R - 2) * S + (s + 1) % S, 1 + (R - 2) * S + s});
  }
  for (int k = 0; k < R - 2; ++k)
    for (int s = 0; s < S; ++s) {
      const int a = 1 + k * S + s, b = 1 + k * S + (s + 1) % S;
      m.faces.push_back({a, a + S, b});
      m.faces.push_back({b, a + S, b + S});
    }
  return m;
}

}  // namespace

TEST_F(DevoxeliseCli, SurfaceModelInRasCentimetresGivesItsLpsGrid) {
  // A sphere of 0.5 cm about (1, 2, 3) cm RAS: in LPS mm, radius 5 about (-10, -20, 30).
  SurfaceMesh m = uv_sphere(Vector3d(1, 2, 3), 0.5);
  const fs::path model = dir_ / "sphere.vtk";
  write_mesh(model, m);  // written untagged below: strip the tag the writer records
  {
    std::ifstream in(model, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), {});
    text.replace(text.find("endoproto SPACE=LPS"), 19, "a model in cm, RAS");
    std::ofstream(model, std::ios::binary) << text;
  }
  const RunResult r = run(model.string() + " --input-frame ras --input-unit cm --grid-spacing 0.5 --mesh " +
                          (dir_ / "m.vtp").string() + " --grid " + (dir_ / "g.nrrd").string() + " --mask " +
                          (dir_ / "k.nrrd").string() + " --report " + (dir_ / "r.json").string() + " --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const DistanceGrid g = read_distance_grid(dir_ / "g.nrrd");
  // The polyhedron's inscribed radius is within 5 (1 - cos(pi / 8)) = 0.38 mm of 5.
  EXPECT_NEAR(g.distance(Vector3d(-10, -20, 30)), -5.0, 0.4);
  EXPECT_GT(g.distance(Vector3d(10, 20, 30)), 0.0);
  const SurfaceMesh out = read_mesh(dir_ / "m.vtp");
  EXPECT_NEAR(out.vertices[0].x(), -10.0, 1e-9);
  EXPECT_NEAR(out.vertices[0].z(), 35.0, 1e-9);
  std::ifstream rj(dir_ / "r.json");
  const auto j = nlohmann::json::parse(rj);
  EXPECT_EQ(j["input"]["kind"], "surface model");
  EXPECT_EQ(j["input"]["unit"], "cm");
  EXPECT_TRUE(fs::exists(dir_ / "k.nrrd"));
}

TEST_F(DevoxeliseCli, SurfaceModelThatEnclosesNothingOrWithScanFlagsIsRefused) {
  // An open square sheet of 10 x 10 mm: its flat rim is capped by a cap on the sheet itself, and
  // the two enclose nothing.
  SurfaceMesh sheet;
  for (int j = 0; j <= 10; ++j)
    for (int i = 0; i <= 10; ++i) sheet.vertices.push_back({double(i), double(j), 0.0});
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 10; ++i) {
      const int a = j * 11 + i;
      sheet.faces.push_back({a, a + 1, a + 12});
      sheet.faces.push_back({a, a + 12, a + 11});
    }
  const fs::path model = dir_ / "sheet.stl";
  write_mesh(model, sheet);
  const std::string outs = " --mesh " + (dir_ / "m.vtp").string() + " --grid " + (dir_ / "g.nrrd").string() +
                           " --report " + (dir_ / "r.json").string();
  expect_clean_failure(model.string() + " --grid-spacing 0.5" + outs, "sheet.stl", "winding number", {"sheet.stl"});
  const fs::path ball = dir_ / "ball.ply";
  write_mesh(ball, uv_sphere(Vector3d(0, 0, 0), 5.0));
  for (const std::string& flags : {std::string(" --grid-spacing 0.5 --iso 3"), std::string(" --grid-spacing 0.5 --seed 0,0,0"),
                                   std::string("")}) {
    const RunResult r = run(ball.string() + flags + outs);
    EXPECT_EQ(r.exit_code, 2) << flags << ": " << r.err;
  }
  // A grid beyond the memory budget is refused before it is allocated.
  expect_clean_failure(ball.string() + " --grid-spacing 0.05 --max-memory-mb 100" + outs, "ball.ply", "grid-spacing",
                       {"sheet.stl", "ball.ply"});
  const fs::path scan = write_sphere("scan.nrrd");
  const RunResult r = run(scan.string() + " --input-unit cm" + outs);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(leftovers({"sheet.stl", "ball.ply", "scan.nrrd"}).empty());
}
