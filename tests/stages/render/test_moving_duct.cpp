// The duct as it moved in a simulated run (stages/render/moving_duct.hpp): a breathing duct's
// frame against the camera moved in the moved mesh, a pulsation's vertices against the analytic
// tubes (straight and curved) scaled radially, the refitted ray casting against the scaled
// tube's exact intersections, and a grid sequence's wall against its blended analytic field.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "formats/error.hpp"
#include "render_test_support.hpp"
#include "stages/render/moving_duct.hpp"
#include "stages/render/renderer.hpp"

using namespace endoproto;
using namespace endoproto::render;
using endoproto::render::testing::Tube;

namespace {

Tube patient_tube() {
  Tube t;
  t.offset = Eigen::Vector3d(-180.0, -140.0, 35.0);  // far from the origin, as patients are
  return t;
}

// The straight tube's axis as a centreline every 0.5 mm, its radius the tube's.
Centreline axis_centreline(const Tube& t) {
  Centreline c;
  c.nodes.resize(2);
  c.nodes[0].kind = NodeKind::Source;
  c.nodes[1].kind = NodeKind::End;
  CentrelineBranch b;
  b.start_node = 0;
  b.end_node = 1;
  for (int k = 0; k <= 80; ++k) {
    CentrelinePoint p;
    p.position_mm = t.offset + Eigen::Vector3d(0, 0, t.length * k / 80.0);
    p.radius_mm = t.radius;
    b.points.push_back(p);
  }
  c.branches.push_back(b);
  return c;
}

TEST(MovingDuct, BreathingStillCameraInTheStillMeshSeesWhatTheMovedCameraSeesInTheMovedMesh) {
  const Tube still = patient_tube();
  Tube moved = still;
  const Eigen::Vector3d o(1.25, -0.75, 2.5);  // a breathing offset, LPS mm
  moved.offset += o;
  Renderer in_still(still.mesh()), in_moved(moved.mesh());
  int differing = 0, worst = 0, pixels = 0;
  for (double z0 : {3.0, 11.0, 24.0}) {
    const Eigen::Vector3d p = moved.offset + Eigen::Vector3d(0.6, -0.4, z0);  // the head, in the world
    const Eigen::Vector3d forward = Eigen::Vector3d(0.2, 0.1, 1.0).normalized();
    const Camera world = make_camera(p, forward, Eigen::Vector3d::UnitY(), 90.0);
    Camera shifted = world;
    shifted.position_mm -= o;  // what endoproto-render casts: the camera displaced by -o(t)
    const RgbImage a = in_moved.render(world, 160, 120), b = in_still.render(shifted, 160, 120);
    ASSERT_EQ(a.rgb.size(), b.rgb.size());
    for (std::size_t i = 0; i < a.rgb.size(); i += 3) {
      int d = 0;
      for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(int(a.rgb[i + c]) - int(b.rgb[i + c])));
      differing += d > 0;
      worst = std::max(worst, d);
      ++pixels;
    }
  }
  // The two scenes differ only by the rounding of the shifted coordinates to single precision
  // (about 1e-6 mm at a few mm from the mesh's centre, which the renderer subtracts first), so a
  // pixel can only change where its ray grazes a triangle's edge and meets the neighbouring
  // facet, whose normal differs by 2 pi / 48: at most 1 pixel in 1000, by a few levels.
  // (Measured: byte-identical, 57600 pixels.)
  EXPECT_LE(differing, pixels / 1000) << "worst difference " << worst;
  EXPECT_LE(worst, 12);
}

TEST(MovingDuct, PulsationMovesTheStraightTubesWallRadiallyBySR) {
  const Tube tube = patient_tube();
  const SurfaceMesh mesh = tube.mesh();
  const DuctDeformation deformation(mesh, axis_centreline(tube), nullptr);
  for (double s : {0.08, -0.05}) {
    WallPose pose;
    pose.radius_scale = s;
    ASSERT_TRUE(deformation.deforms(pose));
    std::vector<Eigen::Vector3d> v;
    deformation.vertices(pose, v);
    ASSERT_EQ(v.size(), mesh.vertices.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      const Eigen::Vector3d a = mesh.vertices[i] - tube.offset, b = v[i] - tube.offset;
      EXPECT_NEAR(b.z(), a.z(), 1e-12) << "vertex " << i << " left its cross-section";
      const double r0 = a.head<2>().norm();
      // The analytic tube scaled radially: the wall at R (1 + s), the caps' centres on the axis.
      const double expect = r0 > 0.0 ? tube.radius * (1.0 + s) : 0.0;
      EXPECT_NEAR(b.head<2>().norm(), expect, 1e-12) << "vertex " << i;
      if (r0 > 0.0) EXPECT_NEAR(b.head<2>().normalized().dot(a.head<2>().normalized()), 1.0, 1e-12);
    }
  }
  WallPose still;
  EXPECT_FALSE(deformation.deforms(still));
}

TEST(MovingDuct, PulsationMovesACurvedTubesWallRadiallyAboutItsArc) {
  // A quarter torus: the arc of radius 30 mm in the xy plane, the lumen 4 mm about it.
  const double rc = 30.0, r = 4.0, s = 0.1;
  const int arcs = 90, around = 32;
  SurfaceMesh mesh;
  auto arc = [&](double u) { return Eigen::Vector3d(rc * std::cos(u), rc * std::sin(u), 0.0); };
  for (int k = 0; k <= arcs; ++k)
    for (int i = 0; i < around; ++i) {
      const double u = 0.5 * std::numbers::pi * k / arcs, w = 2.0 * std::numbers::pi * i / around;
      const Eigen::Vector3d radial(std::cos(u), std::sin(u), 0.0);
      mesh.vertices.push_back(arc(u) + r * (std::cos(w) * radial + std::sin(w) * Eigen::Vector3d::UnitZ()));
    }
  Centreline c;
  c.nodes.resize(2);
  CentrelineBranch b;
  b.start_node = 0;
  b.end_node = 1;
  for (int k = 0; k <= 200; ++k) {  // every 0.24 mm of arc
    CentrelinePoint p;
    p.position_mm = arc(0.5 * std::numbers::pi * k / 200);
    p.radius_mm = r;
    b.points.push_back(p);
  }
  c.branches.push_back(b);
  const DuctDeformation deformation(mesh, c, nullptr);
  WallPose pose;
  pose.radius_scale = s;
  std::vector<Eigen::Vector3d> v;
  deformation.vertices(pose, v);
  // Against the exact arc: the polyline's chords lie within the sagitta rc (1 - cos(du / 2)) =
  // 2.4e-4 mm of the arc and turn the radial direction by about its ratio to r; 1e-3 mm bounds both.
  for (std::size_t i = 0; i < v.size(); ++i) {
    const Eigen::Vector3d p = v[i];
    const double u = std::atan2(p.y(), p.x());
    const Eigen::Vector3d from_arc = p - arc(u);
    EXPECT_NEAR(from_arc.norm(), r * (1.0 + s), 1e-3) << "vertex " << i;
    const Eigen::Vector3d before = mesh.vertices[i] - arc(std::atan2(mesh.vertices[i].y(), mesh.vertices[i].x()));
    EXPECT_NEAR(from_arc.normalized().dot(before.normalized()), 1.0, 1e-6) << "vertex " << i;
  }
}

TEST(MovingDuct, TheRefittedRayCastingHitsThePulsatedTubeAtItsExactDistance) {
  const Tube tube = patient_tube();
  const SurfaceMesh mesh = tube.mesh();
  const DuctDeformation deformation(mesh, axis_centreline(tube), nullptr);
  RendererOptions options;
  options.deformable = true;
  Renderer r(mesh, options);
  for (double s : {0.08, -0.06, 0.0}) {
    WallPose pose;
    pose.radius_scale = s;
    std::vector<Eigen::Vector3d> v;
    deformation.vertices(pose, v);
    const double seconds = r.set_vertices(v);
    EXPECT_GE(seconds, 0.0);
    Tube scaled = tube;
    scaled.radius = tube.radius * (1.0 + s);
    for (int k = 0; k < 24; ++k) {
      const double a = 2.0 * std::numbers::pi * (k + 0.37) / 24.0;
      const Eigen::Vector3d d = Eigen::Vector3d(std::cos(a), std::sin(a), 0.3 * std::sin(3.0 * a)).normalized();
      const Eigen::Vector3d o = tube.offset + Eigen::Vector3d(0.4, -0.3, 17.0);
      const RayHit h = r.intersect(o, d);
      ASSERT_TRUE(h.hit);
      // The exact ray-prism distance of the scaled prism, to single precision (as test_render_tube).
      EXPECT_NEAR(h.distance_mm, scaled.exit_distance(o, d), 1e-4) << "s = " << s << ", ray " << k;
    }
  }
  EXPECT_THROW(r.set_vertices(std::vector<Eigen::Vector3d>(3)), FormatError);
  Renderer still(tube.mesh());
  EXPECT_THROW(still.set_vertices(tube.mesh().vertices), FormatError);
}

// A distance grid of the straight tube of radius `radius` about the z axis (r - radius), 0.25 mm.
DistanceGrid cylinder_grid(double radius) {
  DistanceGrid g;
  g.geometry.size = {57, 57, 25};
  g.geometry.spacing_mm = Eigen::Vector3d(0.25, 0.25, 0.5);
  g.geometry.origin_mm = Eigen::Vector3d(-7.0, -7.0, -1.0);
  for (std::int64_t k = 0; k < 25; ++k)
    for (std::int64_t j = 0; j < 57; ++j)
      for (std::int64_t i = 0; i < 57; ++i) {
        const Eigen::Vector3d p = g.geometry.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
        g.distance_mm.push_back(static_cast<float>(p.head<2>().norm() - radius));
      }
  return g;
}

TEST(MovingDuct, AGridSequencesWallStandsOnTheBlendOfItsFrames) {
  Tube tube;
  tube.length = 10.0;
  tube.rings = 11;
  DuctMotion motion;
  GridSequenceMotion seq;
  seq.time_s = {0.0, 2.0};
  seq.grids = {cylinder_grid(5.0), cylinder_grid(6.0)};
  motion.grid_sequence = seq;
  const SurfaceMesh mesh = tube.mesh();
  const DuctDeformation deformation(mesh, axis_centreline(tube), &motion);
  for (double t : {0.0, 0.5, 2.0}) {
    WallPose pose;
    pose.time_s = t;
    ASSERT_TRUE(deformation.deforms(pose));
    std::vector<Eigen::Vector3d> v;
    deformation.vertices(pose, v);
    // The blend of r - 5 and r - 6 at weight t / 2 is zero at r = 5 + t / 2; the trilinear
    // interpolation of r on 0.25 mm voxels is within h^2 / (8 r) = 1.6e-3 mm of it there.
    const double expect = 5.0 + t / 2.0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (mesh.vertices[i].head<2>().norm() == 0.0) continue;  // the caps' centres
      EXPECT_NEAR(v[i].head<2>().norm(), expect, 3e-3) << "t = " << t << ", vertex " << i;
      EXPECT_NEAR(v[i].z(), mesh.vertices[i].z(), 1e-9);
    }
  }
}

TEST(MovingDuct, TheOverviewsBoxCoversTheDuctOverTheWholeRun) {
  const Tube tube = patient_tube();
  const SurfaceMesh mesh = tube.mesh();
  const DuctDeformation deformation(mesh, axis_centreline(tube), nullptr);
  ChainTrajectory t;
  t.links = 1;
  const double angle = 0.0, force = 0.0;
  for (int i = 0; i < 3; ++i) {
    t.append(0.1 * i, 0.0, &angle, &force);
    const double o[3] = {0.0, 0.0, 4.0 * (i - 1)};
    t.append_wall(o, 0.02 * i);
  }
  const Eigen::AlignedBox3d box = moving_duct_box(mesh, deformation, t);
  // z: from the still box's bottom - 4 to its top + 4, widened by 0.04 R = 0.2 mm.
  EXPECT_NEAR(box.min().z(), tube.offset.z() - 4.0 - 0.2, 1e-9);
  EXPECT_NEAR(box.max().z(), tube.offset.z() + tube.length + 4.0 + 0.2, 1e-9);
  EXPECT_NEAR(box.max().x(), tube.offset.x() + tube.radius + 0.2, 1e-9);
  const WallPose last = wall_pose(t, 2);
  EXPECT_EQ(last.offset_mm, Eigen::Vector3d(0, 0, 4.0));
  EXPECT_EQ(last.radius_scale, 0.04);
  const SurfaceMesh moved = moved_mesh(mesh, deformation, last);
  EXPECT_NEAR((moved.vertices[0] - mesh.vertices[0]).z(), 4.0, 1e-12);
}

}  // namespace
