// Property test over random dense, noisy vessel networks: whatever the input, the stage returns
// a whole, valid centreline (every radius finite and > 0, every point finite, the tree connected
// from the source), never an invalid radius that the writer would refuse.
//
// Each case is a random tree of tubes (a trunk and 6 to 14 side branches leaving from random
// points of earlier tubes at random angles, many of them side by side), radii from one voxel up
// to 2.5 mm, on an anisotropic grid (in-plane 0.4..0.6 mm, slices 0.6..1.2 mm, a rotated axis
// frame for some), with white noise of 0.05..0.25 mm and a ripple on the distance field.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

#include "formats/centreline.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "tests/stages/centreline/analytic_ducts.hpp"

namespace endoproto {
namespace {

using testing::GridSpec;
using testing::Tube;

struct Network {
  GridSpec spec;
  std::vector<Tube> tubes;
  double sigma_mm = 0.0, ripple_mm = 0.0;
};

// A random network inside a box of about 36 x 36 x 30 mm.
Network random_network(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  Network net;
  const double in_plane = uniform(0.4, 0.6), slice = uniform(0.6, 1.2);
  net.spec.spacing_mm = Eigen::Vector3d(in_plane, in_plane, slice);
  net.spec.size = {static_cast<std::int64_t>(std::ceil(36.0 / in_plane)), static_cast<std::int64_t>(std::ceil(36.0 / in_plane)),
                   static_cast<std::int64_t>(std::ceil(30.0 / slice))};
  if (seed % 3 == 1) {
    const Eigen::AngleAxisd rot(uniform(0.1, 0.6), Eigen::Vector3d(uniform(-1, 1), uniform(-1, 1), 1.0).normalized());
    net.spec.direction = rot.toRotationMatrix();
  }
  const double voxel = in_plane;
  // A wavy trunk along z through the box, longer than it so it leaves at both faces.
  const Eigen::Vector3d wobble(uniform(-3, 3), uniform(-3, 3), 0.0);
  const double r_trunk = uniform(1.5, 2.5);
  net.tubes.push_back(testing::make_tube(
      [&](double t) -> Eigen::Vector3d { return Eigen::Vector3d(wobble.x() * std::sin(0.1 * t), wobble.y() * std::cos(0.08 * t), t); },
      [&](double) { return r_trunk; }, -24.0, 24.0, 0.1));
  const int branches = 6 + static_cast<int>(rng() % 9);
  for (int b = 0; b < branches; ++b) {
    const Tube& parent = net.tubes[rng() % net.tubes.size()];
    const std::size_t at = parent.points.size() / 8 + rng() % (parent.points.size() * 3 / 4);
    const Eigen::Vector3d start = parent.points[at];
    const Eigen::Vector3d axis =
        (parent.points[std::min(at + 1, parent.points.size() - 1)] - parent.points[at > 0 ? at - 1 : 0]).normalized();
    // Side by side with the parent (10 degrees) up to perpendicular to it.
    const double angle = uniform(10.0, 90.0) * std::numbers::pi / 180.0;
    const Eigen::Vector3d perp = testing::make_geometry(net.spec).direction.col(0).cross(axis).normalized();
    const Eigen::Vector3d side = Eigen::AngleAxisd(uniform(0, 2 * std::numbers::pi), axis) * perp;
    const Eigen::Vector3d dir = (std::cos(angle) * axis + std::sin(angle) * side).normalized();
    const double r0 = std::min(parent.radius_mm[at], uniform(voxel, 2.0));
    const double r1 = std::max(voxel, r0 * uniform(0.5, 1.0));
    const double length = uniform(6.0, 22.0);
    const Eigen::Vector3d bend(uniform(-0.05, 0.05), uniform(-0.05, 0.05), uniform(-0.05, 0.05));
    net.tubes.push_back(testing::make_tube(
        [&](double t) -> Eigen::Vector3d { return start + t * dir + t * t * bend; },
        [&](double t) { return r0 + (r1 - r0) * t / length; }, 0.0, length, 0.1));
  }
  net.sigma_mm = uniform(0.05, 0.25);
  net.ripple_mm = uniform(0.0, 0.2);
  return net;
}

TEST(CentrelineNetworks, RandomDenseNoisyNetworksGiveAWholeValidTree) {
  // Seeds 1028 and 1030 made negative radii (-0.0076 and -0.0016 mm), most others zero radii
  // at points outside the lumen.
  constexpr int kCases = 24;
  int branches_total = 0;
  for (int c = 0; c < kCases; ++c) {
    const std::uint64_t seed = 1016 + c;
    const Network net = random_network(seed);
    DistanceGrid grid = testing::make_grid(net.spec, net.tubes, 2.0);
    testing::perturb(grid, net.sigma_mm, net.ripple_mm, seed);
    CentrelineOptions options;
    options.where = "network " + std::to_string(seed);
    options.threads = 1;
    CentrelineResult r;
    try {
      r = extract_centreline(grid, options);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "seed " << seed << ": " << e.what();
      continue;
    }
    const Centreline& cl = r.centreline;
    // The writer's own check: finite points, radii >= 0, nodes in range.
    EXPECT_NO_THROW(validate_centreline(cl, options.where)) << "seed " << seed;
    ASSERT_FALSE(cl.branches.empty()) << "seed " << seed;
    int bad = 0;
    for (std::size_t b = 0; b < cl.branches.size(); ++b)
      for (std::size_t i = 0; i < cl.branches[b].points.size(); ++i) {
        const double rad = cl.branches[b].points[i].radius_mm;
        if (!(std::isfinite(rad) && rad > 0.0)) {
          if (bad++ < 3)
            ADD_FAILURE() << "seed " << seed << ": branches[" << b << "].points[" << i << "].radius_mm = " << rad;
        }
      }
    EXPECT_EQ(bad, 0) << "seed " << seed;
    // Whole: every branch reachable from the source node through the branches.
    std::vector<char> reached(cl.nodes.size(), 0);
    reached[0] = 1;
    for (bool grew = true; grew;) {
      grew = false;
      for (const CentrelineBranch& b : cl.branches)
        if (reached[b.start_node] && !reached[b.end_node]) reached[b.end_node] = grew = true;
    }
    for (std::size_t n = 0; n < cl.nodes.size(); ++n) EXPECT_TRUE(reached[n]) << "seed " << seed << " node " << n;
    branches_total += static_cast<int>(cl.branches.size());
  }
  std::printf("%d random networks: %d branches in all\n", kCases, branches_total);
}

}  // namespace
}  // namespace endoproto
