// Forks of branches that leave the trunk side by side: the fork and each branch's first stretch
// lie on the medial axis of the union of the tubes, as a maximum-inscribed-sphere centreline's do.
//
// A Y of straight tubes meeting at the origin: a trunk along +z (radius 5 mm) and two branches in
// the x-z plane at angles a_thick and a_thin from +z (on either side). Near the fork the thinner
// tube runs inside the thicker one: the axis of the thin tube is medial (its inscribed ball
// touches the union's wall) only where it lies at least r_thick - r_thin from the thick tube's
// axis; nearer the fork the medial axis is the thick tube's axis. So the truth of the union's
// medial axis is the trunk's and the thick tube's axes and the thin tube's axis from that point on.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "formats/centreline.hpp"
#include "stages/centreline/extract_centreline.hpp"
#include "tests/stages/centreline/analytic_ducts.hpp"

namespace endoproto {
namespace {

using testing::GridSpec;
using testing::Tube;

double deg(double a) { return a * std::numbers::pi / 180.0; }

// Distance from p to the segment a + s d, s in [0, len] (d unit).
double to_axis(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& d, double len) {
  const double s = std::clamp((p - a).dot(d), 0.0, len);
  return (p - (a + s * d)).norm();
}

struct Fork {
  double r_trunk, r_thick, a_thick_deg, r_thin, a_thin_deg;
  double noise_mm = 0.0;  // white noise on the distance (and a 0.05 mm ripple), when > 0
};

struct ForkFigures {
  double thin_off_mm = 0.0;   // max distance of the thin branch to its medial axis, beyond 1 r
  double thick_off_mm = 0.0;  // the same for the thick branch
  double fork_off_mm = 0.0;   // the fork node's distance to the union's medial axis
  double fork_z_mm = 0.0;     // the fork node's height above the tubes' meeting point
  double fork_depth_deficit_mm = 0.0;  // max inscribed radius in its section within r_thin, less its own
  double thin_medial_z_mm = 0.0;  // where the thin tube's axis becomes medial
};

ForkFigures measure_fork(const Fork& f) {
  const Eigen::Vector3d o(0.0, 0.0, 0.0), up(0.0, 0.0, 1.0);
  const Eigen::Vector3d d_thick(std::sin(deg(f.a_thick_deg)), 0.0, std::cos(deg(f.a_thick_deg)));
  const Eigen::Vector3d d_thin(std::sin(deg(f.a_thin_deg)), 0.0, std::cos(deg(f.a_thin_deg)));
  const double len = 60.0;
  const Tube trunk = testing::straight_tube(o - 0.5 * len * up, up, 0.5 * len, f.r_trunk, f.r_trunk);
  const Tube thick = testing::straight_tube(o + 0.5 * len * d_thick, d_thick, 0.5 * len, f.r_thick, f.r_thick);
  const Tube thin = testing::straight_tube(o + 0.5 * len * d_thin, d_thin, 0.5 * len, f.r_thin, f.r_thin);
  // 0.5 mm voxels, the box from 12 mm below the meeting point to 34 mm above it: each tube leaves
  // it through a face (three openings).
  GridSpec s;
  s.spacing_mm = {0.5, 0.5, 0.5};
  const double x_lo = std::min({-f.r_trunk, 34.0 * std::tan(deg(f.a_thin_deg)) - f.r_thin}) - 1.5;
  const double x_hi = std::max({f.r_trunk, 34.0 * std::tan(deg(f.a_thick_deg)) + f.r_thick}) + 1.5;
  s.size = {static_cast<std::int64_t>(std::ceil((x_hi - x_lo) / 0.5)) + 1,
            static_cast<std::int64_t>(std::ceil((2.0 * f.r_trunk + 3.0) / 0.5)) + 1, 93};
  s.centre_mm = {0.5 * (x_lo + x_hi), 0.0, 11.0};
  DistanceGrid grid = testing::make_grid(s, {trunk, thick, thin}, 1.5);
  if (f.noise_mm > 0.0) testing::perturb(grid, f.noise_mm, 0.05, 7);
  const CentrelineResult r = extract_centreline(grid);
  const Centreline& cl = r.centreline;

  // The medial axis of the union (see the file's comment); s_thin: where the thin axis lies
  // r_thick - r_thin from the thick one.
  const double sep = std::sin(deg(std::abs(f.a_thick_deg - f.a_thin_deg)));
  const double s_thin = (f.r_thick - f.r_thin) / sep;
  auto medial = [&](const Eigen::Vector3d& p) {
    return std::min({to_axis(p, o - len * up, up, len), to_axis(p, o, d_thick, len),
                     to_axis(p, o + s_thin * d_thin, d_thin, len)});
  };
  ForkFigures out;
  out.thin_medial_z_mm = s_thin * d_thin.z();
  int fork = -1;
  for (std::size_t n = 0; n < cl.nodes.size(); ++n)
    if (cl.nodes[n].kind == NodeKind::Bifurcation) fork = static_cast<int>(n);
  EXPECT_GE(fork, 0);
  EXPECT_EQ(cl.branches.size(), 3u);
  if (fork < 0) return out;
  const Eigen::Vector3d fp = cl.nodes[static_cast<std::size_t>(fork)].position_mm;
  out.fork_off_mm = medial(fp);
  out.fork_z_mm = fp.z();
  // The inscribed radius of the union: the largest of the tubes' (r - distance to the axis).
  auto depth = [&](const Eigen::Vector3d& p) {
    return std::max({f.r_trunk - to_axis(p, o - len * up, up, len), f.r_thick - to_axis(p, o, d_thick, len),
                     f.r_thin - to_axis(p, o, d_thin, len)});
  };
  for (double dx = -f.r_thin; dx <= f.r_thin; dx += 0.05)
    for (double dy = -f.r_thin; dy <= f.r_thin; dy += 0.05)
      if (dx * dx + dy * dy <= f.r_thin * f.r_thin)
        out.fork_depth_deficit_mm =
            std::max(out.fork_depth_deficit_mm, depth(fp + Eigen::Vector3d(dx, dy, 0.0)) - depth(fp));
  for (const CentrelineBranch& b : cl.branches) {
    if (b.start_node != fork || b.points.size() < 2) continue;
    // Which tube: the one whose axis the branch's end is nearer.
    const Eigen::Vector3d e = b.points.back().position_mm;
    const bool is_thin = to_axis(e, o, d_thin, len) < to_axis(e, o, d_thick, len);
    const double r_b = is_thin ? f.r_thin : f.r_thick;
    double worst = 0.0, arc = 0.0;
    for (std::size_t i = 1; i < b.points.size(); ++i) {
      arc += (b.points[i].position_mm - b.points[i - 1].position_mm).norm();
      if (arc < r_b) continue;  // the first radius: the line turns from the fork into the branch
      if (arc > 8.0 * r_b) break;
      const Eigen::Vector3d p = b.points[i].position_mm;
      // Beyond where its own axis is medial, a branch runs on it; before, on the medial axis.
      const double own = is_thin ? to_axis(p, o + s_thin * d_thin, d_thin, len) : to_axis(p, o, d_thick, len);
      const bool past = is_thin ? p.z() > out.thin_medial_z_mm + r_b : true;
      worst = std::max(worst, past ? own : medial(p));
    }
    (is_thin ? out.thin_off_mm : out.thick_off_mm) = worst;
  }
  return out;
}

// Tolerances, as fractions of the branch's radius: 0.25 beyond one radius from the fork (the
// sphere-based centreline of VMTK lies within a voxel, 0.1 - 0.17 of these radii); the fork
// within 0.25 of the thin radius of the medial axis, its inscribed radius within 0.1 of the thin
// radius of the largest in its section within a thin radius, and no farther up the thick branch than one
// thin radius beyond where the thin tube's axis becomes medial.
void check_fork(const Fork& f) {
  const ForkFigures m = measure_fork(f);
  std::printf("fork %.1f/%.1f@%.0f/%.1f@%.0f noise %.2f: thin off %.2f mm (%.2f r), thick off %.2f mm, fork off %.2f mm at z %.1f "
              "(thin axis medial from z %.1f), fork's radius %.2f mm below its section's largest\n",
              f.r_trunk, f.r_thick, f.a_thick_deg, f.r_thin, f.a_thin_deg, f.noise_mm, m.thin_off_mm, m.thin_off_mm / f.r_thin,
              m.thick_off_mm, m.fork_off_mm, m.fork_z_mm, m.thin_medial_z_mm,
              m.fork_depth_deficit_mm);
  EXPECT_LE(m.thin_off_mm, 0.25 * f.r_thin);
  EXPECT_LE(m.thick_off_mm, 0.25 * f.r_thick);
  EXPECT_LE(m.fork_off_mm, 0.25 * f.r_thin);
  EXPECT_LE(m.fork_depth_deficit_mm, 0.1 * f.r_thin);
  EXPECT_LE(m.fork_z_mm, m.thin_medial_z_mm + f.r_thin);
}

TEST(CentrelineForks, ThinBranchSideBySideWithAThickOneStartsOnItsOwnMedialAxis) {
  check_fork({5.0, 4.5, 0.0, 3.1, -15.0});
}

TEST(CentrelineForks, BothBranchesLeaningAwayFromTheTrunk) {
  check_fork({5.0, 4.5, 8.0, 3.1, -22.0});
}

TEST(CentrelineForks, EqualishBranchesAtANarrowAngle) {
  check_fork({4.0, 3.5, 10.0, 3.0, -10.0});
}

TEST(CentrelineForks, SideBySideOnANoisyGrid) {
  // 0.1 mm of noise per voxel: the ridges are traced on a distance map that is no cone.
  check_fork({5.0, 4.5, 0.0, 3.1, -15.0, 0.1});
  check_fork({4.0, 3.5, 10.0, 3.0, -10.0, 0.1});
}

TEST(CentrelineForks, AWideForkStaysOnTheMedialAxis) {
  check_fork({4.0, 3.5, 25.0, 2.5, -30.0});
}

}  // namespace
}  // namespace endoproto
