// Existing segmentations in: label maps and 3D Slicer .seg.nrrd segments become smooth sub-voxel
// surfaces (stages/devoxelise/label_selection.hpp, mask_level_set.hpp), checked against analytic
// shapes; the program's --label and --segment, and their bad inputs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>

#include "devoxelise_test_support.hpp"
#include "formats/distance_grid.hpp"
#include "formats/error.hpp"
#include "formats/slicer_segmentation.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "formats/zlib_codec.hpp"
#include "stages/devoxelise/devoxelise.hpp"
#include "stages/devoxelise/label_selection.hpp"
#include "stages/devoxelise/mask_level_set.hpp"
#include "tests/support/process.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using namespace devox_test;

namespace {

// A uint8 mask of {sdf < 0} at the voxel centres.
Volume voxelise(const ImageGeometry& g, const Sdf& sdf, std::uint8_t value = 1) {
  Volume v = make_volume(g, PixelType::UInt8);
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        if (sdf(g.world_from_index(Vector3d(double(i), double(j), double(k)))) < 0.0)
          v.as<std::uint8_t>()[static_cast<size_t>(g.linear_index(i, j, k))] = value;
  return v;
}

std::int64_t count_set(const Volume& m) {
  std::int64_t n = 0;
  for (const auto x : m.as<std::uint8_t>()) n += x != 0;
  return n;
}

// How far a mesh is from the analytic surface it should follow: vertex distances |sdf| (mm), and
// the angle between each face's normal and the sdf's gradient at the face centre (degrees).
struct SurfaceError {
  double mean_distance = 0, max_distance = 0, mean_angle_deg = 0, p95_angle_deg = 0;
};
SurfaceError surface_error(const SurfaceMesh& m, const Sdf& sdf) {
  SurfaceError e;
  const std::vector<Vector3d> wall = wall_vertices(m);  // not the flat caps where a tube leaves the box
  for (const auto& v : wall) {
    const double d = std::abs(sdf(v));
    e.mean_distance += d;
    e.max_distance = std::max(e.max_distance, d);
  }
  e.mean_distance /= static_cast<double>(wall.size());
  std::vector<double> angles;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    if (!m.face_labels.empty() && m.face_labels[f] != 0) continue;  // caps are flat by design
    const Vector3d a = m.vertices[m.faces[f][0]], b = m.vertices[m.faces[f][1]], c = m.vertices[m.faces[f][2]];
    const Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-12) continue;
    const Vector3d p = (a + b + c) / 3.0;
    const double h = 1e-4;
    Vector3d grad;
    for (int q = 0; q < 3; ++q) {
      Vector3d dp = Vector3d::Zero();
      dp[q] = h;
      grad[q] = (sdf(p + dp) - sdf(p - dp)) / (2 * h);
    }
    angles.push_back(std::acos(std::clamp(n.normalized().dot(grad.normalized()), -1.0, 1.0)) * 180.0 / std::numbers::pi);
  }
  for (const double x : angles) e.mean_angle_deg += x;
  e.mean_angle_deg /= static_cast<double>(angles.size());
  std::sort(angles.begin(), angles.end());
  e.p95_angle_deg = angles[static_cast<size_t>(0.95 * static_cast<double>(angles.size() - 1))];
  return e;
}

struct MaskSurface {
  DevoxeliseResult result;
  double mask_volume_mm3 = 0;
};

// The stage's route for a mask: smooth level set, then devoxelise at iso 0.
MaskSurface smooth_surface(const Volume& mask) {
  MaskSurface s;
  s.mask_volume_mm3 = static_cast<double>(count_set(mask)) * mask.geometry.spacing_mm.prod();
  DevoxeliseParams p;
  p.iso = 0.0;
  p.inside = InsideSide::Below;
  p.threads = 2;
  s.result = devoxelise(mask_level_set(mask, {.threads = 2}), p);
  return s;
}

// The staircase the smoothing replaces: the mask itself iso-surfaced half-way between 0 and 1.
DevoxeliseResult staircase_surface(const Volume& mask) {
  DevoxeliseParams p;
  p.iso = 0.5;
  p.threads = 2;
  Volume f = mask;
  return devoxelise(std::move(f), p);
}

}  // namespace

// Truth: a ball of radius 6 mm and a straight tube of radius 3 mm (oblique, leaving the volume
// through two faces), voxelised at their centres on an anisotropic grid (0.6 x 0.6 x 1.0 mm, so
// the stairs are 1 mm tall along z). Tolerances: the enclosed volume within 3 % of the mask's
// voxel volume and within 3 % of the analytic volume; the wall within 0.1 mm of the truth on
// average (a sixth of the finer spacing) and 0.5 mm at worst; the face normals within 5 degrees
// of the truth on average and 10 degrees for 95 % of the faces, where the staircase of the same
// mask is off by more than 20 degrees on average. Measured: ball -1.3 % of the mask, 0.04 mm,
// 3.1 degrees (staircase 23); tube -0.5 %, 0.03 mm, 3.1 degrees.
TEST(MaskLevelSet, BallAndTubeMasksGiveSmoothSurfacesOfTheirVolume) {
  const ImageGeometry g = make_geometry(36, 36, 24, Vector3d(0.6, 0.6, 1.0), Vector3d(-10.3, -10.1, -11.7));
  const Vector3d c(0.23, -0.17, 0.31);
  const Sdf ball = [c](const Vector3d& p) { return sphere_sdf(p, c, 6.0); };
  const Volume ball_mask = voxelise(g, ball);
  const MaskSurface s = smooth_surface(ball_mask);
  const double truth = 4.0 / 3.0 * std::numbers::pi * 216.0;
  const double enclosed = s.result.report.mesh.enclosed_volume_mm3;
  EXPECT_NEAR(enclosed, s.mask_volume_mm3, 0.03 * s.mask_volume_mm3);
  EXPECT_NEAR(enclosed, truth, 0.03 * truth);
  EXPECT_EQ(s.result.report.mesh.genus(), 0);
  EXPECT_EQ(s.result.report.mesh.components, 1);
  const SurfaceError e = surface_error(s.result.mesh, ball);
  const SurfaceError stairs = surface_error(staircase_surface(ball_mask).mesh, ball);
  std::printf("ball: enclosed %.1f mm^3, mask %.1f, truth %.1f; distance mean %.3f max %.3f mm; normal mean %.1f p95 %.1f deg "
              "(staircase %.1f, %.1f)\n",
              enclosed, s.mask_volume_mm3, truth, e.mean_distance, e.max_distance, e.mean_angle_deg, e.p95_angle_deg,
              stairs.mean_angle_deg, stairs.p95_angle_deg);
  EXPECT_LT(e.mean_distance, 0.1);
  EXPECT_LT(e.max_distance, 0.5);
  EXPECT_LT(e.mean_angle_deg, 5.0);
  EXPECT_LT(e.p95_angle_deg, 10.0);
  EXPECT_GT(stairs.mean_angle_deg, 20.0);
  // Every voxel keeps its side: thresholding the level set gives the mask back.
  EXPECT_EQ(count_set(s.result.mask), count_set(ball_mask));

  const Vector3d axis = Vector3d(0.3, -0.2, 1.0).normalized();
  const Sdf tube = [c, axis](const Vector3d& p) { return tube_sdf(p, c, axis, 3.0); };
  const Volume tube_mask = voxelise(g, tube);
  const MaskSurface t = smooth_surface(tube_mask);
  EXPECT_NEAR(t.result.report.mesh.enclosed_volume_mm3, t.mask_volume_mm3, 0.03 * t.mask_volume_mm3);
  const SurfaceError te = surface_error(t.result.mesh, tube);
  std::printf("tube: enclosed %.1f mm^3, mask %.1f; distance mean %.3f max %.3f mm; normal mean %.1f p95 %.1f deg\n",
              t.result.report.mesh.enclosed_volume_mm3, t.mask_volume_mm3, te.mean_distance, te.max_distance,
              te.mean_angle_deg, te.p95_angle_deg);
  EXPECT_LT(te.mean_distance, 0.1);
  EXPECT_LT(te.max_distance, 0.5);
  EXPECT_LT(te.mean_angle_deg, 5.0);
  EXPECT_LT(te.p95_angle_deg, 10.0);
}

// Truth: a map holding three labels (two balls and a tube, uint16 values 2, 7 and 300): each
// label's mask is exactly its voxels; an absent label is refused naming the labels present.
TEST(LabelSelection, TakesOneLabelOfSeveralAndRefusesAnAbsentOne) {
  const ImageGeometry g = make_geometry(30, 20, 20, Vector3d(0.5, 0.5, 0.5));
  Volume map = make_volume(g, PixelType::UInt16);
  auto& m = map.as<std::uint16_t>();
  std::int64_t expected[3] = {0, 0, 0};
  for (std::int64_t n = 0; n < g.voxel_count(); ++n) {
    const Vector3d p = g.world_from_index(Vector3d(double(n % 30), double((n / 30) % 20), double(n / 600)));
    if (sphere_sdf(p, Vector3d(3, 5, 5), 2.5) < 0) m[n] = 2, ++expected[0];
    else if (sphere_sdf(p, Vector3d(11, 5, 5), 2.0) < 0) m[n] = 7, ++expected[1];
    else if (tube_sdf(p, Vector3d(7, 5, 5), Vector3d(1, 0, 0), 1.0) < 0) m[n] = 300, ++expected[2];
  }
  EXPECT_EQ(count_set(label_mask(map, 2, "map.nii.gz")), expected[0]);
  EXPECT_EQ(count_set(label_mask(map, 7, "map.nii.gz")), expected[1]);
  EXPECT_EQ(count_set(label_mask(map, 300, "map.nii.gz")), expected[2]);
  try {
    label_mask(map, 5, "map.nii.gz");
    ADD_FAILURE() << "label 5 accepted";
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()), "map.nii.gz: label: 5 is absent from the map (labels present: 2 7 300)");
  }
}

namespace {

// A .seg.nrrd as 3D Slicer 5 writes it (raw encoding here), from `layers` uint8 volumes on `g`:
// one layer gives the 3D layout, several the 4D one with the layers on the first axis.
struct SegSpec {
  std::string name;
  int layer;
  int label;
};
void write_seg_nrrd(const fs::path& path, const ImageGeometry& g, const std::vector<Volume>& layers,
                    const std::vector<SegSpec>& segments, bool gzip = false) {
  const bool layered = layers.size() > 1;
  std::ostringstream h;
  h << "NRRD0004\n# Complete NRRD file format specification at:\n# http://teem.sourceforge.net/nrrd/format.html\n"
    << "type: unsigned char\ndimension: " << (layered ? 4 : 3) << "\nspace: left-posterior-superior\nsizes: ";
  if (layered) h << layers.size() << " ";
  h << g.size[0] << " " << g.size[1] << " " << g.size[2] << "\nspace directions: " << (layered ? "none " : "");
  for (int a = 0; a < 3; ++a) {
    const Vector3d d = g.direction.col(a) * g.spacing_mm[a];
    h << "(" << d.x() << "," << d.y() << "," << d.z() << ")" << (a < 2 ? " " : "\n");
  }
  h << "kinds: " << (layered ? "list " : "") << "domain domain domain\nencoding: " << (gzip ? "gzip" : "raw") << "\n"
    << "space origin: (" << g.origin_mm.x() << "," << g.origin_mm.y() << "," << g.origin_mm.z() << ")\n"
    << "Segmentation_ContainedRepresentationNames:=Binary labelmap|Closed surface|\n"
    << "Segmentation_MasterRepresentation:=Binary labelmap\n"
    << "Segmentation_ReferenceImageExtentOffset:=0 0 0\n";
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const std::string p = "Segment" + std::to_string(k) + "_";
    h << p << "Color:=0.5 0.68 0.5\n" << p << "ColorAutoGenerated:=1\n"
      << p << "Extent:=0 " << g.size[0] - 1 << " 0 " << g.size[1] - 1 << " 0 " << g.size[2] - 1 << "\n"
      << p << "ID:=Segment_" << k + 1 << "\n" << p << "LabelValue:=" << segments[k].label << "\n"
      << p << "Layer:=" << segments[k].layer << "\n" << p << "Name:=" << segments[k].name << "\n"
      << p << "NameAutoGenerated:=0\n" << p << "Tags:=Segmentation.Status:inprogress|TerminologyEntry:Segmentation "
      << "category and type - 3D Slicer General Anatomy list~SCT^85756007^Tissue~SCT^85756007^Tissue~^^~"
         "Anatomic codes - DICOM master list~^^~^^|\n";
  }
  h << "\n";
  std::string data;
  for (std::int64_t n = 0; n < g.voxel_count(); ++n)
    for (const Volume& l : layers) data.push_back(static_cast<char>(l.as<std::uint8_t>()[static_cast<size_t>(n)]));
  std::ofstream(path, std::ios::binary) << h.str() << (gzip ? deflate_gzip(data) : data);
}

}  // namespace

// Truth: the voxels written. 3D layout: two segments in one layer with label values 1 and 2.
// 4D layout: a ball and a tube that overlap, on layers 0 and 1. Each segment read back is
// exactly its voxels; a name not in the file is refused listing the names.
TEST(SlicerSegmentation, ReadsSegmentsOfThe3dAnd4dLayouts) {
  const fs::path dir = fs::temp_directory_path() / ("seg-nrrd-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const ImageGeometry g = make_geometry(24, 16, 12, Vector3d(0.5, 0.5, 0.8), Vector3d(-3, 2, 1),
                                        Eigen::Vector3d(-1, -1, 1).asDiagonal());
  const Sdf ball = [&](const Vector3d& p) { return sphere_sdf(p, g.world_from_index(Vector3d(6, 8, 6)), 2.0); };
  const Sdf tube = [&](const Vector3d& p) { return tube_sdf(p, g.world_from_index(Vector3d(12, 8, 6)), Vector3d(1, 0, 0), 1.2); };
  const Volume ball_mask = voxelise(g, ball), tube_mask = voxelise(g, tube);
  {  // 3D: the tube minus the ball with label 2 beside the ball with label 1.
    Volume labels = make_volume(g, PixelType::UInt8);
    std::int64_t tube_only = 0;
    for (std::int64_t n = 0; n < g.voxel_count(); ++n) {
      const bool b = ball_mask.as<std::uint8_t>()[n], t = tube_mask.as<std::uint8_t>()[n];
      labels.as<std::uint8_t>()[n] = b ? 1 : t ? 2 : 0;
      tube_only += t && !b;
    }
    write_seg_nrrd(dir / "flat.seg.nrrd", g, {labels}, {{"ball", 0, 1}, {"tube", 0, 2}});
    const LabelSegmentation s = read_slicer_segmentation(dir / "flat.seg.nrrd");
    ASSERT_EQ(s.layers.size(), 1u);
    ASSERT_EQ(s.segments.size(), 2u);
    EXPECT_EQ(s.segments[1].id, "Segment_2");
    EXPECT_TRUE(s.layers[0].geometry.same_grid(g, 1e-12));
    EXPECT_EQ(segment_mask(s, "ball", "flat").as<std::uint8_t>(), ball_mask.as<std::uint8_t>());
    EXPECT_EQ(count_set(segment_mask(s, "tube", "flat")), tube_only);
  }
  {  // 4D: overlapping segments on two layers, gzip-compressed as Slicer writes by default.
    write_seg_nrrd(dir / "layers.seg.nrrd", g, {ball_mask, tube_mask}, {{"ball", 0, 1}, {"tube", 1, 1}}, true);
    const LabelSegmentation s = read_slicer_segmentation(dir / "layers.seg.nrrd");
    ASSERT_EQ(s.layers.size(), 2u);
    EXPECT_TRUE(s.layers[1].geometry.same_grid(g, 1e-12));
    EXPECT_EQ(segment_mask(s, "ball", "layers").as<std::uint8_t>(), ball_mask.as<std::uint8_t>());
    EXPECT_EQ(segment_mask(s, "tube", "layers").as<std::uint8_t>(), tube_mask.as<std::uint8_t>());
    try {
      segment_mask(s, "aorta", "layers.seg.nrrd");
      ADD_FAILURE() << "a missing segment accepted";
    } catch (const FormatError& e) {
      EXPECT_EQ(std::string(e.what()), "layers.seg.nrrd: segment: no segment named 'aorta' (segments: 'ball', 'tube')");
    }
    // A plain NRRD reader still refuses the 4D file.
    EXPECT_THROW(read_nrrd(dir / "layers.seg.nrrd"), FormatError);
  }
  {  // Bad segment metadata names its key.
    write_seg_nrrd(dir / "bad.seg.nrrd", g, {ball_mask}, {{"ball", 3, 1}});
    try {
      read_slicer_segmentation(dir / "bad.seg.nrrd");
      ADD_FAILURE() << "layer 3 of 1 accepted";
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("bad.seg.nrrd: Segment0_Layer: 3"), std::string::npos) << e.what();
    }
  }
  fs::remove_all(dir);
}

namespace {

class DevoxeliseLabelsCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("devoxelise-labels-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  endoproto::testing::RunResult run(const std::string& args) const {
    return endoproto::testing::run_program("endoproto-devoxelise", args);
  }
  std::string outs() const {
    return " --mesh " + (dir_ / "o.vtp").string() + " --grid " + (dir_ / "o.nrrd").string() + " --report " +
           (dir_ / "o.json").string();
  }
  std::size_t files() const { return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), {})); }
  fs::path dir_;
};

}  // namespace

// A uint16 NIfTI label map (labels 3 and 9) and a 4D .seg.nrrd through the program: the report's
// lumen is the label's voxels (exact) and its surface encloses their volume within 3 %; a label
// absent from the map and a segment name not in the file exit 1 with one line naming the file
// and the field, and write nothing.
TEST_F(DevoxeliseLabelsCli, LabelAndSegmentFlags) {
  const ImageGeometry g = make_geometry(40, 30, 30, Vector3d(0.5, 0.5, 0.5));
  const Sdf ball = [](const Vector3d& p) { return sphere_sdf(p, Vector3d(5.1, 7.2, 7.3), 4.0); };
  const Sdf tube = [](const Vector3d& p) { return tube_sdf(p, Vector3d(10, 7.2, 7.3), Vector3d(1, 0, 0), 1.5); };
  const Volume b = voxelise(g, ball), t = voxelise(g, tube);
  Volume map = make_volume(g, PixelType::UInt16);
  for (std::int64_t n = 0; n < g.voxel_count(); ++n)
    map.as<std::uint16_t>()[n] = b.as<std::uint8_t>()[n] ? 3 : t.as<std::uint8_t>()[n] ? 9 : 0;
  write_volume(dir_ / "labels.nii.gz", map);
  const double voxel = 0.125;

  auto r = run((dir_ / "labels.nii.gz").string() + " --label 3" + outs());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json j = nlohmann::json::parse(std::ifstream(dir_ / "o.json"));
  EXPECT_EQ(j["voxels"]["lumen"].get<std::int64_t>(), count_set(b));
  EXPECT_NEAR(j["mesh"]["enclosed_volume_mm3"].get<double>(), count_set(b) * voxel, 0.03 * count_set(b) * voxel);
  EXPECT_EQ(j["parameters"]["label"], 3);

  write_seg_nrrd(dir_ / "s.seg.nrrd", g, {b, t}, {{"ball", 0, 1}, {"vessel", 1, 1}});
  r = run((dir_ / "s.seg.nrrd").string() + " --segment vessel" + outs());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(std::ifstream(dir_ / "o.json"));
  EXPECT_EQ(j["voxels"]["lumen"].get<std::int64_t>(), count_set(t));
  EXPECT_EQ(j["parameters"]["segment"], "vessel");
  EXPECT_EQ(j["mesh"]["boundary_edges"], 0);

  for (const char* f : {"o.vtp", "o.nrrd", "o.json"}) fs::remove(dir_ / f);
  const std::size_t inputs = files();
  const std::vector<std::pair<std::string, std::string>> bad = {
      {(dir_ / "labels.nii.gz").string() + " --label 4", "labels.nii.gz: label: 4 is absent from the map (labels present: 3 9)"},
      {(dir_ / "s.seg.nrrd").string() + " --segment aorta", "s.seg.nrrd: segment: no segment named 'aorta'"},
  };
  for (const auto& [args, message] : bad) {
    r = run(args + outs());
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
    EXPECT_EQ(files(), inputs) << args;
  }
  // Flags that make no sense with a segmentation are usage errors.
  EXPECT_EQ(run((dir_ / "labels.nii.gz").string() + " --label 3 --iso 100" + outs()).exit_code, 2);
  EXPECT_EQ(run((dir_ / "s.seg.nrrd").string() + " --segment ball --label 3" + outs()).exit_code, 2);
}

// Real data: the mask of VMTK's final level set of the aorta angiogram (its voxels below zero,
// 0.88 x 0.88 x 1.5 mm) through --label's route, against VMTK's own sub-voxel surface (the level
// set's zero, distance estimated as phi / |grad phi| by trilinear sampling). Tolerances: enclosed
// volume within 3 % of the mask's; the wall closer to VMTK's surface on average than the
// staircase of the same mask is, and within a sixth of the finest spacing (0.15 mm). Measured:
// -0.9 % of the mask, 0.090 mm (the staircase: 0.238 mm).
TEST(MaskLevelSet, VmtkAortaMaskAgainstVmtkSurface) {
  const fs::path data = fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta" / "aorta-final-levelset.mha";
  if (!fs::exists(data)) {
    if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << data;
    GTEST_SKIP() << "no " << data;
  }
  const Volume level_set = read_volume(data);
  Volume mask = make_volume(level_set.geometry, PixelType::UInt8);
  for (std::int64_t n = 0; n < level_set.voxel_count(); ++n) mask.as<std::uint8_t>()[n] = level_set.as<float>()[n] < 0;
  DistanceGrid vmtk{level_set.geometry, level_set.as<float>()};
  const auto distance_to_vmtk = [&](const SurfaceMesh& m) {
    double sum = 0;
    const std::vector<Vector3d> wall = wall_vertices(m);
    for (const auto& v : wall) {
      const DistanceSample s = vmtk.sample(v);
      sum += std::abs(s.distance_mm) / std::max(1e-6, s.gradient.norm());
    }
    return sum / static_cast<double>(wall.size());
  };
  const auto t0 = std::chrono::steady_clock::now();
  const MaskSurface s = smooth_surface(mask);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double ours = distance_to_vmtk(s.result.mesh);
  const double stairs = distance_to_vmtk(staircase_surface(mask).mesh);
  std::printf("aorta mask: %lld voxels, enclosed %.0f mm^3 (mask %.0f); mean distance to VMTK's surface %.3f mm "
              "(staircase %.3f); %.2f s\n",
              static_cast<long long>(count_set(mask)), s.result.report.mesh.enclosed_volume_mm3, s.mask_volume_mm3, ours,
              stairs, seconds);
  EXPECT_NEAR(s.result.report.mesh.enclosed_volume_mm3, s.mask_volume_mm3, 0.03 * s.mask_volume_mm3);
  EXPECT_LT(ours, stairs);
  EXPECT_LT(ours, 0.15);
}
