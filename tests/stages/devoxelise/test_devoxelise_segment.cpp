// Segmentation: Otsu against a histogram whose optimum is known, the Gaussian filter against
// its analytic moments, components and hole filling against hand-built masks with known
// 26/6-connectivity, and every error naming the input and the field.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "devoxelise_test_support.hpp"
#include "formats/error.hpp"
#include "stages/devoxelise/segment.hpp"

using namespace endoproto;
using namespace devox_test;

namespace {

// phi = -1 on the listed scan voxels, +1 elsewhere.
std::vector<float> field(const ImageGeometry& g, const std::vector<std::array<std::int64_t, 3>>& inside) {
  std::vector<float> phi(static_cast<size_t>(g.voxel_count()), 1.0f);
  for (const auto& v : inside) phi[static_cast<size_t>(g.linear_index(v[0], v[1], v[2]))] = -1.0f;
  return phi;
}

bool kept(const Segmentation& s, std::int64_t i, std::int64_t j, std::int64_t k) {
  return s.mask.inside[static_cast<size_t>(s.mask.index(i + 1, j + 1, k + 1))] != 0;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(DevoxeliseSegment, OtsuMaximisesTheBetweenClassVariance) {
  // Truth: the between-class variance w0 w1 (m0 - m1)^2 computed directly from the samples for
  // 4000 candidate thresholds; Otsu's threshold (1024 bins) must reach its maximum within
  // 0.1 %, for overlapping and for separated, equal and unequal classes.
  std::mt19937_64 rng(5);
  const double settings[3][4] = {{300, 1200, 40, 3.0}, {300, 1200, 250, 1.0}, {100, 400, 60, 0.3}};
  for (const auto& st : settings) {
    std::normal_distribution<double> a(st[0], st[2]), b(st[1], st[2]);
    std::vector<float> w;
    const int nb = 10000, na = static_cast<int>(st[3] * nb);
    for (int n = 0; n < na; ++n) w.push_back(static_cast<float>(a(rng)));
    for (int n = 0; n < nb; ++n) w.push_back(static_cast<float>(b(rng)));
    auto between = [&w](double t) {
      double n0 = 0, n1 = 0, s0 = 0, s1 = 0;
      for (float x : w) (x < t ? (n0 += 1, s0 += x) : (n1 += 1, s1 += x));
      if (n0 == 0 || n1 == 0) return 0.0;
      const double m0 = s0 / n0, m1 = s1 / n1, N = n0 + n1;
      return (n0 / N) * (n1 / N) * (m0 - m1) * (m0 - m1);
    };
    const auto [lo, hi] = std::minmax_element(w.begin(), w.end());
    double best = 0.0;
    for (int c = 1; c < 4000; ++c) best = std::max(best, between(*lo + (*hi - *lo) * c / 4000.0));
    const double t = otsu_threshold(w);
    EXPECT_GE(between(t), 0.999 * best) << "modes " << st[0] << ", " << st[1];
    EXPECT_GT(t, st[0]);
    EXPECT_LT(t, st[1]);
  }
  // Symmetric overlapping classes: the optimum is the midpoint.
  std::normal_distribution<double> a(300, 150), b(1200, 150);
  std::vector<float> v;
  for (int n = 0; n < 20000; ++n) {
    v.push_back(static_cast<float>(a(rng)));
    v.push_back(static_cast<float>(b(rng)));
  }
  EXPECT_NEAR(otsu_threshold(v), 750.0, 20.0);
}

TEST(DevoxeliseSegment, GaussianHasUnitMassAndVarianceSigmaSquaredPerAxisInMm) {
  const ImageGeometry g = make_geometry(41, 31, 25, Vector3d(0.5, 0.8, 1.2));
  std::vector<float> v(static_cast<size_t>(g.voxel_count()), 0.0f);
  const std::int64_t ci = 20, cj = 15, ck = 12;
  v[static_cast<size_t>(g.linear_index(ci, cj, ck))] = 1.0f;
  const double sigma = 1.5;  // mm: 3, 1.9 and 1.25 voxels
  gaussian_smooth(v, g, sigma, 3);
  double mass = 0.0, m2[3] = {0, 0, 0};
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const double w = v[static_cast<size_t>(g.linear_index(i, j, k))];
        mass += w;
        m2[0] += w * std::pow((i - ci) * 0.5, 2);
        m2[1] += w * std::pow((j - cj) * 0.8, 2);
        m2[2] += w * std::pow((k - ck) * 1.2, 2);
      }
  EXPECT_NEAR(mass, 1.0, 1e-5);
  // A sampled Gaussian's variance is sigma^2 up to the truncation at 3 sigma (-1.1 %) and the
  // sampling (+h^2/12 at most): within 3 %.
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(m2[a] / mass, sigma * sigma, 0.03 * sigma * sigma) << "axis " << a;

  // A linear ramp is unchanged away from the border (a symmetric kernel is exact on it).
  std::vector<float> ramp(static_cast<size_t>(g.voxel_count()));
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i)
        ramp[static_cast<size_t>(g.linear_index(i, j, k))] = static_cast<float>(0.3 * i - 0.2 * j + 0.7 * k);
  std::vector<float> smoothed = ramp;
  gaussian_smooth(smoothed, g, 1.0, 2);
  EXPECT_NEAR(smoothed[static_cast<size_t>(g.linear_index(20, 15, 12))], ramp[static_cast<size_t>(g.linear_index(20, 15, 12))], 1e-4);
}

TEST(DevoxeliseSegment, LargestComponentOrTheSeededOneWith26Connectivity) {
  const ImageGeometry g = make_geometry(12, 10, 10, Vector3d(0.5, 0.5, 0.5));
  std::vector<std::array<std::int64_t, 3>> in;
  // A 3x3x3 block, a voxel touching it by a corner only (26-connected to it), and a separate
  // 2x1x1 pair far away.
  for (int k = 1; k <= 3; ++k)
    for (int j = 1; j <= 3; ++j)
      for (int i = 1; i <= 3; ++i) in.push_back({i, j, k});
  in.push_back({4, 4, 4});
  in.push_back({9, 7, 7});
  in.push_back({10, 7, 7});
  const std::vector<float> phi = field(g, in);

  SegmentOptions o;
  const Segmentation largest = segment_lumen(phi, g, o);
  EXPECT_EQ(largest.counts.threshold_voxels, 30);
  EXPECT_EQ(largest.counts.components, 2);
  EXPECT_EQ(largest.counts.component_voxels, 28);
  EXPECT_TRUE(kept(largest, 4, 4, 4));
  EXPECT_FALSE(kept(largest, 9, 7, 7));

  o.seed_mm = g.world_from_index(Vector3d(9.6, 7.2, 6.9));  // nearest voxel (10, 7, 7)
  const Segmentation seeded = segment_lumen(phi, g, o);
  EXPECT_EQ(seeded.counts.component_voxels, 2);
  EXPECT_TRUE(kept(seeded, 9, 7, 7));
  EXPECT_FALSE(kept(seeded, 2, 2, 2));
  EXPECT_EQ(seeded.counts.seed_voxel, (std::array<std::int64_t, 3>{10, 7, 7}));

  // A seed just off the lumen (its voxel background, a lumen voxel among its neighbours).
  o.seed_mm = g.world_from_index(Vector3d(8.0, 7.0, 7.0));
  EXPECT_EQ(segment_lumen(phi, g, o).counts.seed_voxel, (std::array<std::int64_t, 3>{9, 7, 7}));
}

TEST(DevoxeliseSegment, FillsCavitiesButNotTunnelsToTheBorder) {
  const ImageGeometry g = make_geometry(11, 11, 11, Vector3d(1.0, 1.0, 1.0));
  // A hollow cube shell 2..8 with a 5^3 cavity 3..7.
  std::vector<std::array<std::int64_t, 3>> shell;
  for (int k = 2; k <= 8; ++k)
    for (int j = 2; j <= 8; ++j)
      for (int i = 2; i <= 8; ++i)
        if (i == 2 || i == 8 || j == 2 || j == 8 || k == 2 || k == 8) shell.push_back({i, j, k});
  const Segmentation closed = segment_lumen(field(g, shell), g, SegmentOptions{});
  EXPECT_EQ(closed.counts.hole_voxels, 125);
  EXPECT_EQ(closed.counts.kept_voxels, 343);
  EXPECT_TRUE(kept(closed, 5, 5, 5));

  // Opening one face voxel: the cavity is 6-connected to the outside, nothing is filled.
  std::vector<std::array<std::int64_t, 3>> open;
  for (const auto& v : shell)
    if (!(v[0] == 5 && v[1] == 5 && v[2] == 2)) open.push_back(v);
  const Segmentation opened = segment_lumen(field(g, open), g, SegmentOptions{});
  EXPECT_EQ(opened.counts.hole_voxels, 0);
  EXPECT_FALSE(kept(opened, 5, 5, 5));

  // Removing an edge voxel of the shell instead joins cavity and outside only diagonally: for
  // 6-connected background that is still a closed cavity.
  std::vector<std::array<std::int64_t, 3>> notched;
  for (const auto& v : shell)
    if (!(v[0] == 2 && v[1] == 2 && v[2] == 5)) notched.push_back(v);
  const Segmentation n = segment_lumen(field(g, notched), g, SegmentOptions{});
  EXPECT_EQ(n.counts.hole_voxels, 125);
}

TEST(DevoxeliseSegment, ErrorsNameTheInputAndTheField) {
  const ImageGeometry g = make_geometry(8, 8, 8, Vector3d(0.5, 0.5, 0.5));
  SegmentOptions o;
  o.where = "scan.mha";
  const std::string empty = error_of([&] { segment_lumen(field(g, {}), g, o); });
  EXPECT_NE(empty.find("scan.mha: iso:"), std::string::npos) << empty;

  const std::vector<float> phi = field(g, {{2, 2, 2}, {3, 2, 2}});
  o.seed_mm = Vector3d(100.0, 0.0, 0.0);
  const std::string outside = error_of([&] { segment_lumen(phi, g, o); });
  EXPECT_NE(outside.find("scan.mha: seed:"), std::string::npos) << outside;
  EXPECT_NE(outside.find("outside the volume"), std::string::npos) << outside;

  o.seed_mm = g.world_from_index(Vector3d(6, 6, 6));
  const std::string background = error_of([&] { segment_lumen(phi, g, o); });
  EXPECT_NE(background.find("scan.mha: seed:"), std::string::npos) << background;
  EXPECT_NE(background.find("no lumen component"), std::string::npos) << background;
}
