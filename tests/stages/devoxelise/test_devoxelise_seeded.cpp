// The seeded lumen segmentation (seeded_segment.hpp) against truths:
//  - an analytic phantom: a tube with a bright ball pressed against it, of the same intensity,
//    which the threshold's seed component joins to the tube and the seeded method leaves out;
//  - the real MR angiogram (../shared/data/vmtk-aorta): VMTK's level set (Dice within 5 mm of its
//    lumen, as the threshold's test) and its surface (mean distance);
//  - the real contrast CT (../shared/data/tcia-pancreas-ct): no reference segmentation, so the
//    anatomy's own checks - in every axial slice between the seeds one disc of an aorta's radius,
//    the whole one component of genus 0.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "devoxelise_test_support.hpp"
#include "reference_overlap.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "stages/devoxelise/devoxelise.hpp"
#include "stages/devoxelise/signed_distance.hpp"

namespace fs = std::filesystem;
using namespace endoproto;
using namespace devox_test;

namespace {

bool have(const fs::path& p) {
  if (fs::exists(p)) return true;
  if (std::getenv("CI")) ADD_FAILURE() << "real data missing under CI: " << p;
  return false;
}

// Mean distance from the vertices and face centroids of `from` to the surface `to`, mm.
double mean_distance(const SurfaceMesh& from, const SurfaceMesh& to) {
  const MeshDistance md(to, 2);
  double s = 0.0;
  for (const auto& v : from.vertices) s += md.closest(v).distance_mm;
  for (const auto& f : from.faces)
    s += md.closest((from.vertices[static_cast<size_t>(f[0])] + from.vertices[static_cast<size_t>(f[1])] +
                     from.vertices[static_cast<size_t>(f[2])]) /
                    3.0)
             .distance_mm;
  return s / double(from.vertices.size() + from.faces.size());
}

// 8-connected components of the mask's axial slice k and their total area, voxels.
int slice_components(const std::vector<std::uint8_t>& m, const ImageGeometry& g, std::int64_t k, std::int64_t* area) {
  const std::int64_t nx = g.size[0], ny = g.size[1];
  std::vector<int> label(static_cast<size_t>(nx * ny), 0);
  int n = 0;
  *area = 0;
  std::vector<std::int64_t> stack;
  for (std::int64_t q = 0; q < nx * ny; ++q) {
    if (!m[static_cast<size_t>(k * nx * ny + q)] || label[static_cast<size_t>(q)]) continue;
    label[static_cast<size_t>(q)] = ++n;
    stack.push_back(q);
    while (!stack.empty()) {
      const std::int64_t v = stack.back();
      stack.pop_back();
      ++*area;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const std::int64_t i = v % nx + di, j = v / nx + dj;
          if (i < 0 || j < 0 || i >= nx || j >= ny) continue;
          const std::int64_t w = i + nx * j;
          if (m[static_cast<size_t>(k * nx * ny + w)] && !label[static_cast<size_t>(w)])
            label[static_cast<size_t>(w)] = n, stack.push_back(w);
        }
    }
  }
  return n;
}

// Largest inscribed disc radius of the mask's slice k, mm: brute force over the inside voxels and
// the outside voxels next to one (the nearest outside voxel of any inside one is among those).
double inscribed_disc_mm(const std::vector<std::uint8_t>& m, const ImageGeometry& g, std::int64_t k) {
  const std::int64_t nx = g.size[0], ny = g.size[1];
  auto at = [&](std::int64_t i, std::int64_t j) {
    return i >= 0 && j >= 0 && i < nx && j < ny && m[static_cast<size_t>(k * nx * ny + i + nx * j)];
  };
  std::vector<std::int64_t> in, out;
  for (std::int64_t j = 0; j < ny; ++j)
    for (std::int64_t i = 0; i < nx; ++i) {
      if (at(i, j)) {
        in.push_back(i + nx * j);
        continue;
      }
      bool rim = false;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) rim |= at(i + di, j + dj);
      if (rim) out.push_back(i + nx * j);
    }
  double best = 0.0;
  for (auto a : in) {
    double near = std::numeric_limits<double>::infinity();
    for (auto b : out)
      near = std::min(near, std::hypot(double(a % nx - b % nx) * g.spacing_mm[0], double(a / nx - b / nx) * g.spacing_mm[1]));
    best = std::max(best, near);
  }
  return best;
}

}  // namespace

// A tube (radius 3 mm along z) touching a ball of radius 5 mm of the same intensity, with noise:
// the partial-volume edges join them in a bright neck (a vertebra against the aorta), so the
// threshold at half maximum keeps the ball with the tube; the seeded method must leave it out.
// Tolerances: of the ball's voxels more than 1.5 mm outside the tube at most 2 % kept (the
// threshold keeps at least 95 %); between the seeds, Dice against the tube >= 0.95 without the
// ball and >= 0.92 with it (the threshold at the exact iso scores 1.00 without it: the seeded
// edge level, half way from the 90th percentile to the background, lies a little off the
// phantom's; with the ball the rest is the geometric cut at 1.4 radii where no intensity tells
// the two apart). Genus 0, one component, the path's radius within 0.75 mm of 3.
TEST(DevoxeliseSeeded, LeavesOutABrightBallTouchingTheTube) {
  const ImageGeometry g = make_geometry(64, 64, 64, Vector3d(0.5, 0.5, 0.5), Vector3d(-16, -16, -16));
  const Vector3d ball(8.0, 0.0, 0.0);
  auto tube = [](const Vector3d& p) { return tube_sdf(p, Vector3d::Zero(), Vector3d::UnitZ(), 3.0); };
  auto blob = [&](const Vector3d& p) { return sphere_sdf(p, ball, 5.0); };
  Intensity in;
  in.noise_sigma = 40.0;
  in.sigma_pv_mm = 0.4;
  const Volume with_ball = make_phantom(g, [&](const Vector3d& p) { return std::min(tube(p), blob(p)); }, in);
  const Volume tube_only = make_phantom(g, tube, in);

  // Fraction of the ball's far voxels kept, and Dice with the tube between the seeds (|z| <= 10).
  auto score = [&](const Volume& mask) {
    std::int64_t far = 0, far_kept = 0, both = 0, ours = 0, truth = 0;
    const auto& m = mask.as<std::uint8_t>();
    for (std::int64_t k = 0; k < g.size[2]; ++k)
      for (std::int64_t j = 0; j < g.size[1]; ++j)
        for (std::int64_t i = 0; i < g.size[0]; ++i) {
          const Vector3d p = g.world_from_index(Vector3d(double(i), double(j), double(k)));
          const bool kept = m[static_cast<size_t>(g.linear_index(i, j, k))] != 0;
          if (blob(p) < 0.0 && tube(p) > 1.5) far += 1, far_kept += kept;
          if (std::fabs(p.z()) <= 10.0) both += kept && tube(p) < 0.0, ours += kept, truth += tube(p) < 0.0;
        }
    return std::array<double, 2>{double(far_kept) / double(far), 2.0 * double(both) / double(ours + truth)};
  };

  DevoxeliseParams thr;
  thr.iso = in.iso();
  thr.smooth_sigma_mm = 0.5;
  thr.seed_mm = Vector3d(0, 0, 0);
  thr.threads = 2;
  const auto t = score(devoxelise(with_ball, thr).mask);
  const auto t_alone = score(devoxelise(tube_only, thr).mask);

  DevoxeliseParams p;
  p.seeds_mm = {Vector3d(0, 0, -10), Vector3d(0, 0, 10)};
  p.threads = 2;
  const DevoxeliseResult r = devoxelise(with_ball, p);
  const auto s = score(r.mask);
  const auto s_alone = score(devoxelise(tube_only, p).mask);
  std::printf("ball touching the tube: threshold keeps %.3f of it, seeded %.4f; Dice with the tube: seeded %.4f "
              "(%.4f without the ball, the threshold %.4f); genus %lld\n",
              t[0], s[0], s[1], s_alone[1], t_alone[1], static_cast<long long>(r.report.mesh.genus()));
  EXPECT_GE(t[0], 0.95);  // the threshold joins them: the test can fail
  EXPECT_LE(s[0], 0.02);
  EXPECT_GE(s_alone[1], 0.95);
  EXPECT_GE(s[1], 0.92);
  EXPECT_EQ(r.report.mesh.genus(), 0);
  EXPECT_EQ(r.report.mesh.components, 1);
  ASSERT_TRUE(r.report.seeded.has_value());
  EXPECT_NEAR(r.report.seeded->radius_median_mm, 3.0, 0.75);
}

// The raw MR angiogram with seeds only (the aorta case's source and two iliac ends, LPS): Dice
// >= 0.93 against VMTK's level set within 5 mm of its lumen (the threshold at 1050 gives 0.89,
// test_devoxelise_aorta) and a symmetric mean distance <= 0.5 mm to its surface.
TEST(DevoxeliseSeeded, AortaMatchesVmtkLevelSet) {
  const fs::path dir = fs::path(ENDOPROTO_SHARED_DATA) / "vmtk-aorta";
  if (!have(dir / "aorta.mha")) GTEST_SKIP() << "no " << dir;
  const Volume levelset = read_volume(dir / "aorta-final-levelset.mha");
  Volume scan = read_volume(dir / "aorta.mha");
  ASSERT_TRUE(scan.geometry.same_grid(levelset.geometry));
  DevoxeliseParams p;
  p.seeds_mm = {Vector3d(-222.1, -175.9, 21.7), Vector3d(-234.4, -101.3, 29.0), Vector3d(-210.2, -103.0, 31.7)};
  p.threads = 2;
  p.where = "aorta.mha";
  const DevoxeliseResult r = devoxelise(std::move(scan), p);
  EXPECT_EQ(r.report.mesh.components, 1);

  const double dice = overlap_near_reference(r.mask, levelset, 5.0).dice;
  MeshReadOptions ras;
  ras.file_frame = Frame::RAS;
  const SurfaceMesh reference = read_mesh(dir / "aorta-surface.vtp", ras);
  const double mean = 0.5 * (mean_distance(r.mesh, reference) + mean_distance(reference, r.mesh));
  std::printf("aorta seeded: Dice %.4f, symmetric mean distance %.3f mm, genus %lld, lumen %.0f mm^3\n", dice, mean,
              static_cast<long long>(r.report.mesh.genus()), r.report.lumen_volume_mm3);
  EXPECT_GE(dice, 0.93);
  EXPECT_LE(mean, 0.5);
}

// The contrast CT, cropped around the aorta (x -40..70, y 40..170 mm: the spine, both kidneys'
// medial halves, the heart's back) to keep the test small; the sample case's seeds. In every
// axial slice between the first and the last seed: one 8-connected component, equivalent radius
// 6..14 mm (the data README: 8-13 mm), an inscribed disc of at least 0.8 of it (a disc, not a
// disc with a bridge to a neighbour); the whole: one component, genus 0.
TEST(DevoxeliseSeeded, CtAortaIsOneDiscPerSlice) {
  const fs::path dir = fs::path(ENDOPROTO_SHARED_DATA) / "tcia-pancreas-ct" / "dicom";
  if (!have(dir)) GTEST_SKIP() << "no " << dir;
  const Volume full = read_volume(dir);
  const ImageGeometry& fg = full.geometry;
  const Eigen::Vector3d lo = fg.index_from_world(Vector3d(-40, 40, 0)), hi = fg.index_from_world(Vector3d(70, 170, 0));
  const std::int64_t i0 = std::lround(lo.x()), j0 = std::lround(lo.y()), i1 = std::lround(hi.x()), j1 = std::lround(hi.y());
  ImageGeometry g = fg;
  g.size = {i1 - i0 + 1, j1 - j0 + 1, fg.size[2]};
  g.origin_mm = fg.world_from_index(Vector3d(double(i0), double(j0), 0));
  Volume crop = make_volume(g, PixelType::Float32);
  const std::vector<float> values = full.to_float32();
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        crop.as<float>()[static_cast<size_t>(g.linear_index(i, j, k))] =
            values[static_cast<size_t>(fg.linear_index(i0 + i, j0 + j, k))];

  DevoxeliseParams p;
  p.seeds_mm = {Vector3d(27.7, 129.0, 475.91), Vector3d(30.7, 126.3, 415.91), Vector3d(27.5, 113.6, 355.91),
                Vector3d(25.3, 99.0, 295.91),  Vector3d(20.0, 90.5, 265.91),  Vector3d(14.8, 80.4, 235.91),
                Vector3d(11.8, 77.7, 205.91)};
  p.threads = 2;
  p.where = "tcia-pancreas-ct";
  const DevoxeliseResult r = devoxelise(std::move(crop), p);
  const auto& m = r.mask.as<std::uint8_t>();
  const std::int64_t k_first = std::lround(g.index_from_world(p.seeds_mm.front()).z());
  const std::int64_t k_last = std::lround(g.index_from_world(p.seeds_mm.back()).z());
  int bad = 0;
  double r_min = 1e9, r_max = 0.0;
  for (std::int64_t k = std::min(k_first, k_last); k <= std::max(k_first, k_last); ++k) {
    std::int64_t area = 0;
    const int n = slice_components(m, g, k, &area);
    const double r_eq = std::sqrt(double(area) * g.spacing_mm[0] * g.spacing_mm[1] / M_PI);
    const double r_in = n > 0 ? inscribed_disc_mm(m, g, k) : 0.0;
    r_min = std::min(r_min, r_eq), r_max = std::max(r_max, r_eq);
    const bool ok = n == 1 && r_eq >= 6.0 && r_eq <= 14.0 && r_in >= 0.8 * r_eq;
    if (!ok) ++bad, ADD_FAILURE() << "slice " << k << ": " << n << " component(s), r_eq " << r_eq << " mm, inscribed " << r_in;
  }
  std::printf("CT aorta: %lld slices, %d bad, equivalent radius %.1f..%.1f mm, genus %lld, %lld component(s), %.0f mm^3\n",
              static_cast<long long>(std::abs(k_first - k_last) + 1), bad, r_min, r_max,
              static_cast<long long>(r.report.mesh.genus()), static_cast<long long>(r.report.mesh.components),
              r.report.lumen_volume_mm3);
  EXPECT_EQ(r.report.mesh.genus(), 0);
  EXPECT_EQ(r.report.mesh.components, 1);
}

// A seed on the duct between two others (here on the path from the first to the second, which
// holds its voxel) changes nothing: the same lumen as with the two alone, and it is no end.
TEST(DevoxeliseSeeded, ASeedOnThePathBetweenOthersChangesNothing) {
  const ImageGeometry g = make_geometry(32, 32, 64, Vector3d(0.5, 0.5, 0.5), Vector3d(-8, -8, -16));
  Intensity in;
  in.noise_sigma = 20.0;
  const Volume v = make_phantom(
      g, [](const Vector3d& p) { return tube_sdf(p, Vector3d::Zero(), Vector3d::UnitZ(), 2.5); }, in);
  DevoxeliseParams two;
  two.seeds_mm = {Vector3d(0, 0, -10), Vector3d(0, 0, 10)};
  two.threads = 2;
  DevoxeliseParams three = two;
  three.seeds_mm.push_back(Vector3d(0, 0, 0));
  const DevoxeliseResult a = devoxelise(v, two), b = devoxelise(v, three);
  EXPECT_EQ(b.report.mesh.genus(), 0);
  EXPECT_EQ(b.report.mesh.components, 1);
  EXPECT_EQ(a.mask.as<std::uint8_t>(), b.mask.as<std::uint8_t>());
}
