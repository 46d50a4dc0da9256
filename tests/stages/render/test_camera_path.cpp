// Camera paths along a centreline: unit smooth forwards, an up vector carried by parallel
// transport (checked against the holonomy of a helix, an analytic value), no flip where the path
// turns through the vertical, the route from the source through parent branches, bad options.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "formats/centreline.hpp"
#include "formats/error.hpp"
#include "stages/render/camera_path.hpp"

using namespace endoproto;
using namespace endoproto::render;

namespace {

constexpr double kPi = std::numbers::pi;

Centreline from_points(const std::vector<Eigen::Vector3d>& pts) {
  Centreline c;
  CentrelineBranch b;
  for (const auto& p : pts) {
    CentrelinePoint q;
    q.position_mm = p;
    q.radius_mm = 3.0;
    b.points.push_back(q);
  }
  c.branches.push_back(b);
  build_nodes(c);
  return c;
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / kPi;
}

void expect_orthonormal_and_smooth(const std::vector<Camera>& cams, double max_turn_deg) {
  for (std::size_t i = 0; i < cams.size(); ++i) {
    EXPECT_NEAR(cams[i].forward.norm(), 1.0, 1e-12);
    EXPECT_NEAR(cams[i].up.norm(), 1.0, 1e-12);
    EXPECT_NEAR(cams[i].forward.dot(cams[i].up), 0.0, 1e-12);
    if (i > 0) {
      EXPECT_LT(angle_deg(cams[i - 1].forward, cams[i].forward), max_turn_deg) << "forward jumps at " << i;
      EXPECT_LT(angle_deg(cams[i - 1].up, cams[i].up), max_turn_deg) << "up jumps at " << i;
    }
  }
}

TEST(CameraPath, StraightLineKeepsForwardAndUpExactly) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 40; ++i) pts.push_back(Eigen::Vector3d(10.0, -20.0, 5.0) + 0.5 * i * Eigen::Vector3d(0, 0.6, 0.8));
  FlythroughOptions o;
  o.step_mm = 0.7;
  const std::vector<Camera> cams = flythrough_cameras(from_points(pts), o);
  // 20 mm at 0.7 mm per frame: frames at 0, 0.7, ..., 19.6 and the far end.
  ASSERT_EQ(cams.size(), 30u);
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const double s = std::min(0.7 * static_cast<double>(i), 20.0);
    EXPECT_LT((cams[i].position_mm - (pts[0] + s * Eigen::Vector3d(0, 0.6, 0.8))).norm(), 1e-9);
    EXPECT_LT((cams[i].forward - Eigen::Vector3d(0, 0.6, 0.8)).norm(), 1e-12);
    EXPECT_LT((cams[i].up - cams[0].up).norm(), 1e-12);
  }
  // The default first up is anterior (-y, LPS) made orthogonal to the path.
  const Eigen::Vector3d f(0, 0.6, 0.8), a(0, -1, 0);
  EXPECT_LT((cams[0].up - (a - a.dot(f) * f).normalized()).norm(), 1e-12);
}

TEST(CameraPath, HelixUpTurnsByTheHolonomyOfParallelTransport) {
  // x = R cos t, y = R sin t, z = c t. The tangent keeps a constant angle alpha with z and turns
  // about z at 1/rho rad per mm (rho = sqrt(R^2 + c^2)). An up vector carried without twist turns,
  // relative to the frame (horizontal normal, T x normal), by cos(alpha) / rho rad per mm: the
  // helix's torsion. A fixed world up projected on the view plane would not turn at all.
  const double R = 10.0, c = 3.0, rho = std::hypot(R, c);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 4000; ++i) {
    const double t = 4.0 * kPi * i / 4000.0;  // two turns, 0.03 mm apart
    pts.push_back(Eigen::Vector3d(R * std::cos(t), R * std::sin(t), c * t));
  }
  FlythroughOptions o;
  o.step_mm = 0.25;
  o.smoothing_mm = 1.5;
  const std::vector<Camera> cams = flythrough_cameras(from_points(pts), o);
  expect_orthonormal_and_smooth(cams, 3.0);
  // Skip the ends, where the chord is one-sided.
  const std::size_t a = 20, b = cams.size() - 20;
  auto twist = [&](std::size_t i) {
    const Eigen::Vector3d& f = cams[i].forward;
    const Eigen::Vector3d e1 = Eigen::Vector3d::UnitZ().cross(f).normalized();  // horizontal
    const Eigen::Vector3d e2 = f.cross(e1);
    return std::atan2(cams[i].up.dot(e2), cams[i].up.dot(e1));
  };
  double total = 0.0, cos_alpha = 0.0;
  for (std::size_t i = a; i < b; ++i) {
    double d = twist(i + 1) - twist(i);
    d = std::remainder(d, 2.0 * kPi);
    total += d;
    cos_alpha += cams[i].forward.z();
  }
  cos_alpha /= static_cast<double>(b - a);
  // The smoothed tangent's own angle with z is measured (the chord shortens the circle part
  // by sin(a)/a); the helix's is c / rho = 0.287.
  EXPECT_NEAR(cos_alpha, c / rho, 5e-3);
  const double arc = 0.25 * static_cast<double>(b - a);
  const double expected = cos_alpha / rho * arc;  // radians
  EXPECT_NEAR(std::abs(total), expected, 1e-2 * expected) << "total twist " << total << " rad over " << arc << " mm";
}

TEST(CameraPath, UpNeverFlipsWhenThePathTurnsThroughTheVertical) {
  // Most of a circle in the x-z plane: the path runs straight down, along the bottom, then
  // straight up (+z, where a fixed superior world up would be undefined), and over the top.
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 600; ++i) {
    const double t = -0.9 * kPi + 1.8 * kPi * i / 600.0;
    pts.push_back(Eigen::Vector3d(-150.0 + 15.0 * std::sin(t), -120.0, 40.0 - 15.0 * std::cos(t)));
  }
  FlythroughOptions o;
  o.step_mm = 0.5;
  o.initial_up = Eigen::Vector3d::UnitZ();
  const std::vector<Camera> cams = flythrough_cameras(from_points(pts), o);
  expect_orthonormal_and_smooth(cams, 3.0);
  // Planar path: the transported up stays in the plane (no twist) and turns with the tangent.
  for (const Camera& cam : cams) EXPECT_NEAR(cam.up.y(), 0.0, 1e-9);
  // Where the path runs straight up, up is horizontal.
  std::size_t climb = 0;
  for (std::size_t i = 0; i < cams.size(); ++i)
    if (cams[i].forward.z() > cams[climb].forward.z()) climb = i;
  EXPECT_GT(cams[climb].forward.z(), 0.999);
  EXPECT_NEAR(std::abs(cams[climb].up.x()), 1.0, 1e-3);
}

TEST(CameraPath, TransportUpIsContinuousOverManyFrames) {
  // Random-walk-like but smooth path: a sum of sines; check no drift out of orthonormality.
  std::vector<Eigen::Vector3d> pos, fwd;
  for (int i = 0; i < 20000; ++i) {
    const double s = 0.05 * i;
    pos.push_back(Eigen::Vector3d(3 * std::sin(0.3 * s), 2 * std::sin(0.17 * s + 1), s));
    fwd.push_back(Eigen::Vector3d(0.9 * std::cos(0.3 * s), 0.34 * std::cos(0.17 * s + 1), 1.0).normalized());
  }
  const auto ups = transport_up(pos, fwd, Eigen::Vector3d::UnitX());
  for (std::size_t i = 0; i < ups.size(); ++i) {
    EXPECT_NEAR(ups[i].norm(), 1.0, 1e-12);
    EXPECT_NEAR(ups[i].dot(fwd[i]), 0.0, 1e-12);
    if (i > 0) {
      ASSERT_LT(angle_deg(ups[i - 1], ups[i]), 1.0);
    }
  }
}

TEST(CameraPath, FliesFromTheSourceThroughTheParentBranch) {
  // A trunk from the source to a bifurcation at z = 10, then two children; flying to child 2
  // runs the trunk first.
  Centreline c;
  auto branch = [](Eigen::Vector3d a, Eigen::Vector3d b, int n) {
    CentrelineBranch br;
    for (int i = 0; i <= n; ++i) {
      CentrelinePoint p;
      p.position_mm = a + (b - a) * i / n;
      p.radius_mm = 2.0;
      br.points.push_back(p);
    }
    return br;
  };
  c.branches.push_back(branch({0, 0, 0}, {0, 0, 10}, 10));
  c.branches.push_back(branch({0, 0, 10}, {5, 0, 15}, 10));
  c.branches.push_back(branch({0, 0, 10}, {-5, 0, 15}, 10));
  build_nodes(c);
  ASSERT_EQ(c.branches.size(), 3u);
  int child = -1;
  for (int b = 0; b < 3; ++b)
    if (c.branches[static_cast<std::size_t>(b)].points.back().position_mm.x() < -4.9) child = b;
  ASSERT_GE(child, 0);
  const auto path = source_to_branch_end(c, child);
  ASSERT_EQ(path.size(), 21u);  // 11 trunk points, then 10 more (the junction once)
  EXPECT_LT((path.front() - Eigen::Vector3d(0, 0, 0)).norm(), 1e-12);
  EXPECT_LT((path[10] - Eigen::Vector3d(0, 0, 10)).norm(), 1e-12);
  EXPECT_LT((path.back() - Eigen::Vector3d(-5, 0, 15)).norm(), 1e-12);

  FlythroughOptions o;
  o.branch = child;
  o.step_mm = 1.0;
  const auto cams = flythrough_cameras(c, o);
  // 10 mm of trunk + 7.07 mm of child: frames at 0..17 mm and the end.
  EXPECT_EQ(cams.size(), 19u);
  EXPECT_LT((cams.back().position_mm - Eigen::Vector3d(-5, 0, 15)).norm(), 1e-9);
}

TEST(CameraPath, RefusesBadOptions) {
  const Centreline c = from_points({{0, 0, 0}, {0, 0, 10}});
  auto message = [&](FlythroughOptions o, std::size_t max_frames = 1000000) {
    try {
      flythrough_cameras(c, o, "cl.vtp", max_frames);
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  FlythroughOptions o;
  o.branch = 3;
  EXPECT_NE(message(o).find("cl.vtp: branch: index 3 out of range"), std::string::npos);
  o = {};
  o.step_mm = 0.0;
  EXPECT_NE(message(o).find("cl.vtp: step_mm:"), std::string::npos);
  o = {};
  o.step_mm = 1e-6;
  EXPECT_NE(message(o, 1000).find("cl.vtp: step_mm:"), std::string::npos);
  o = {};
  o.smoothing_mm = -1.0;
  EXPECT_NE(message(o).find("cl.vtp: smoothing_mm:"), std::string::npos);
  o = {};
  o.initial_up = Eigen::Vector3d(0, 0, 1);  // along the path
  EXPECT_NE(message(o).find("cl.vtp: initial_up:"), std::string::npos);
  // A path along the default up (antero-posterior): falls back to superior, no error.
  const Centreline ap = from_points({{0, 0, 0}, {0, -10, 0}});
  const auto cams = flythrough_cameras(ap, FlythroughOptions{});
  EXPECT_LT((cams[0].up - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
}

}  // namespace
