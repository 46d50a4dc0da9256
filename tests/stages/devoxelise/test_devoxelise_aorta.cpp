// The real MR angiogram (../shared/data/vmtk-aorta, read-only; README there).
// Truths: aorta-surface.vtp, the zero iso-surface of aorta-final-levelset.mha (in RAS; read
// with file_frame = RAS, which flips x and y into LPS), and the level set's lumen (< 0).
// Tolerances (the issue's): symmetric mean surface distance <= 0.05 mm and Hausdorff <= 0.3 mm
// for the level set at iso 0; for the raw scan by intensity, one component, watertight, and
// within 5 mm of the reference lumen Dice >= 0.88 and recall >= 0.97.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "formats/mesh_io/mesh_io.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "stages/devoxelise/devoxelise.hpp"
#include "stages/devoxelise/signed_distance.hpp"
#include "reference_overlap.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {

fs::path aorta_dir() { return fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta"; }

bool have_data() {
  if (fs::exists(aorta_dir() / "aorta.mha") && fs::exists(aorta_dir() / "aorta-final-levelset.mha")) return true;
  if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << aorta_dir();
  return false;
}

// Distances from samples of `from` (its vertices and face centroids) to the surface `to`.
std::vector<double> surface_distances(const SurfaceMesh& from, const SurfaceMesh& to) {
  const MeshDistance md(to, 2);
  std::vector<double> d;
  for (const auto& v : from.vertices) d.push_back(md.closest(v).distance_mm);
  for (const auto& f : from.faces)
    d.push_back(md.closest((from.vertices[static_cast<size_t>(f[0])] + from.vertices[static_cast<size_t>(f[1])] +
                            from.vertices[static_cast<size_t>(f[2])]) /
                           3.0)
                    .distance_mm);
  return d;
}

// The aorta's lumen at the level set's deepest point (found once in the level set, LPS mm).
Eigen::Vector3d deepest_point(const Volume& levelset) {
  const auto& v = levelset.as<float>();
  const auto at = std::min_element(v.begin(), v.end()) - v.begin();
  const auto& g = levelset.geometry;
  return g.world_from_index(Eigen::Vector3d(double(at % g.size[0]), double((at / g.size[0]) % g.size[1]),
                                            double(at / (g.size[0] * g.size[1]))));
}

}  // namespace

TEST(DevoxeliseAorta, LevelSetAtIsoZeroReproducesTheReferenceSurface) {
  if (!have_data()) GTEST_SKIP() << "no " << aorta_dir();
  Volume levelset = read_volume(aorta_dir() / "aorta-final-levelset.mha");
  DevoxeliseParams p;
  p.iso = 0.0;
  p.inside = InsideSide::Below;
  p.threads = 2;
  p.where = "aorta-final-levelset.mha";
  const DevoxeliseResult r = devoxelise(std::move(levelset), p);
  EXPECT_TRUE(r.report.mesh.closed_manifold());
  EXPECT_EQ(r.report.mesh.components, 1);
  EXPECT_EQ(r.report.counts.threshold_voxels, 11590);  // the data README's count

  MeshReadOptions ras;
  ras.file_frame = Frame::RAS;
  const SurfaceMesh reference = read_mesh(aorta_dir() / "aorta-surface.vtp", ras);
  const std::vector<double> a = surface_distances(r.mesh, reference), b = surface_distances(reference, r.mesh);
  double sa = 0, sb = 0, hd = 0;
  for (double x : a) {
    sa += x;
    hd = std::max(hd, x);
  }
  for (double x : b) {
    sb += x;
    hd = std::max(hd, x);
  }
  const double mean = 0.5 * (sa / a.size() + sb / b.size());
  std::printf("aorta level set: %lld faces (reference %zu), symmetric mean %.4f mm, Hausdorff %.4f mm\n",
              static_cast<long long>(r.report.mesh.faces), reference.faces.size(), mean, hd);
  EXPECT_LE(mean, 0.05);
  EXPECT_LE(hd, 0.3);

  // Read as if it were LPS (the frame mistake), the reference is centimetres away: the
  // comparison can fail.
  const SurfaceMesh wrong = read_mesh(aorta_dir() / "aorta-surface.vtp");
  const std::vector<double> w = surface_distances(wrong, r.mesh);
  double sw = 0;
  for (double x : w) sw += x;
  EXPECT_GT(sw / w.size(), 5.0);
}

TEST(DevoxeliseAorta, RawScanByIntensityGivesOneWatertightLumenMatchingTheReference) {
  if (!have_data()) GTEST_SKIP() << "no " << aorta_dir();
  const Volume levelset = read_volume(aorta_dir() / "aorta-final-levelset.mha");
  Volume scan = read_volume(aorta_dir() / "aorta.mha");
  ASSERT_TRUE(scan.geometry.same_grid(levelset.geometry));

  // Threshold 1050: half-way between the background (about 250, data README 50..600) and the
  // lumen's median (about 1850) - the half-maximum edge of a bright vessel - with 1 mm
  // pre-smoothing against noise. Otsu (about 790 here) also counts the bright non-vascular
  // tissue and leaks into it (Dice about 0.83).
  DevoxeliseParams p;
  p.iso = 1050.0;
  p.smooth_sigma_mm = 1.0;
  p.seed_mm = deepest_point(levelset);
  p.threads = 2;
  p.where = "aorta.mha";
  const DevoxeliseResult r = devoxelise(std::move(scan), p);
  EXPECT_TRUE(r.report.mesh.closed_manifold());
  EXPECT_EQ(r.report.mesh.components, 1);

  // Where the reference speaks: voxels within 5 mm of its lumen.
  const auto [dice, recall] = devox_test::overlap_near_reference(r.mask, levelset, 5.0);
  std::printf("aorta raw scan at 1050, smoothing 1 mm: Dice %.4f, recall %.4f, %lld faces, lumen %.0f mm^3\n", dice,
              recall, static_cast<long long>(r.report.mesh.faces), r.report.lumen_volume_mm3);
  EXPECT_GE(dice, 0.88);
  EXPECT_GE(recall, 0.97);
}
