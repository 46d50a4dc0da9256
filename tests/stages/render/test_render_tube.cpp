// The renderer inside an analytic closed tube: hit distances against the exact ray-prism
// intersection, the headlight's brightness against its formula, determinism over threads and
// packet sizes, the inside test, and refused input.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "formats/error.hpp"
#include "render_test_support.hpp"
#include "stages/render/renderer.hpp"

using namespace endoproto;
using namespace endoproto::render;
using endoproto::render::testing::Tube;

namespace {

// Single-precision rays: a direction carries ~1e-7 relative error, which moves the hit of a ray
// meeting the wall at grazing angle alpha by about t * 1e-7 / sin(alpha). Away from grazing
// (and for the distances of these fixtures, t < 60 mm) that stays below this bound.
constexpr double kDistanceTol = 1e-4;

Tube far_tube() {
  Tube t;
  // Far from the origin, as patient coordinates are: the renderer must keep the precision.
  t.offset = Eigen::Vector3d(-180.0, -140.0, 35.0);
  return t;
}

TEST(RenderTube, CentrePixelSeesTheCapAtTheAnalyticDistance) {
  const Tube tube = far_tube();
  Renderer r(tube.mesh());
  for (double z0 : {1.0, 7.5, 20.0, 33.3}) {
    // Off the axis, so the centre ray does not pass through the cap's fan centre vertex.
    const Eigen::Vector3d pos = tube.offset + Eigen::Vector3d(0.3, -0.2, z0);
    const Camera cam = make_camera(pos, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(), 60.0);
    RgbImage img;
    DepthImage depth;
    r.render(cam, 65, 49, Headlight{}, img, &depth);
    const float centre = depth.distance_mm[static_cast<std::size_t>(24 * 65 + 32)];
    EXPECT_NEAR(centre, tube.length - z0, kDistanceTol) << "camera at z = " << z0;
  }
}

TEST(RenderTube, RayPerpendicularToTheAxisHitsTheWallAtTheRadius) {
  const Tube tube = far_tube();
  Renderer r(tube.mesh());
  const double apothem = tube.radius * std::cos(std::numbers::pi / tube.sides);
  for (int k = 0; k < 36; ++k) {
    const double a = 2.0 * std::numbers::pi * (k + 0.37) / 36.0;
    const Eigen::Vector3d d(std::cos(a), std::sin(a), 0.0);
    const Eigen::Vector3d o = tube.offset + Eigen::Vector3d(0, 0, 13.7);
    const RayHit h = r.intersect(o, d);
    ASSERT_TRUE(h.hit);
    // Exact for the polygon: apothem / cos(angle from the side's mid-direction).
    EXPECT_NEAR(h.distance_mm, tube.exit_distance(o, d), kDistanceTol);
    // And the circle it approximates: between the apothem R cos(pi/n) and R, i.e. within
    // R (1 - cos(pi / n)) = 0.0107 mm of the radius for R = 5 mm, n = 48.
    EXPECT_GE(h.distance_mm, apothem - kDistanceTol);
    EXPECT_LE(h.distance_mm, tube.radius + kDistanceTol);
    // The outward normal of the side that was hit is horizontal and faces the ray.
    EXPECT_NEAR(h.normal.z(), 0.0, 1e-12);
    EXPECT_GT(h.normal.dot(d), std::cos(std::numbers::pi / tube.sides) - 1e-9);
  }
}

TEST(RenderTube, EveryPixelDepthMatchesTheExactIntersection) {
  const Tube tube = far_tube();
  Renderer r(tube.mesh());
  struct View {
    Eigen::Vector3d pos, forward, up;
    double fov;
  };
  const View views[] = {
      {{0.5, 0.4, 5.0}, {0.0, 0.0, 1.0}, {0.0, 1.0, 0.0}, 90.0},
      {{-1.0, 2.0, 20.0}, {1.0, 0.3, -0.2}, {0.0, 0.0, 1.0}, 120.0},
      {{2.0, -1.5, 35.0}, {-0.2, 0.1, -1.0}, {1.0, 0.0, 0.0}, 70.0},
  };
  for (const View& v : views) {
    const Camera cam = make_camera(tube.offset + v.pos, v.forward, v.up, v.fov);
    RgbImage img;
    DepthImage depth;
    const int w = 80, h = 60;
    const RenderStats s = r.render(cam, w, h, Headlight{}, img, &depth);
    EXPECT_EQ(s.rays, w * h);
    EXPECT_EQ(s.hits, w * h) << "a closed tube seen from inside: every ray hits";
    double worst = 0.0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const Eigen::Vector3d d = pixel_ray(cam, w, h, x, y);
        const double truth = tube.exit_distance(cam.position_mm, d);
        const double got = depth.distance_mm[static_cast<std::size_t>(y * w + x)];
        // Relative bound for the long grazing rays (see kDistanceTol).
        worst = std::max(worst, std::abs(got - truth) / (1.0 + truth / 10.0));
      }
    EXPECT_LT(worst, kDistanceTol);
  }
}

// The model of headlight.hpp, written out independently of the renderer's tables.
int expected_level(double albedo, double ambient, double gain, double r0, double gamma, double r, double cos) {
  const double e = ambient + gain * cos / (1.0 + (r / r0) * (r / r0));
  return static_cast<int>(std::lround(255.0 * std::pow(std::clamp(albedo * e, 0.0, 1.0), 1.0 / gamma)));
}

TEST(RenderTube, BrightnessFallsWithDistanceAsTheLightModelSays) {
  const Tube tube = far_tube();
  Renderer r(tube.mesh());
  Headlight light;
  int previous = 256;
  // From the nearest cap distance (2 mm) to the farthest (38 mm).
  for (double z0 : {38.0, 30.0, 20.0, 12.0, 6.0, 2.0}) {
    const double dist = tube.length - z0;
    const Camera cam =
        make_camera(tube.offset + Eigen::Vector3d(0.3, -0.2, z0), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(), 40.0);
    RgbImage img = r.render(cam, 33, 33, light);
    const std::uint8_t* px = &img.rgb[static_cast<std::size_t>(3 * (16 * 33 + 16))];
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(px[c],
                  expected_level(light.albedo[static_cast<std::size_t>(c)], light.ambient, light.gain,
                                 light.reference_mm, light.gamma, dist, 1.0),
                  1)
          << "channel " << c << " at " << dist << " mm";
    EXPECT_LT(static_cast<int>(px[0]), previous) << "not darker at " << dist << " mm";
    previous = px[0];
  }

  // Linear display, no ambient, white wall: the inverse-square law and Lambert's cosine directly.
  Headlight linear;
  linear.ambient = 0.0;
  linear.gamma = 1.0;
  linear.albedo = {1.0, 1.0, 1.0};
  linear.reference_mm = 1.0;
  linear.gain = 100.0;
  const double d1 = 10.0, d2 = 20.0;
  auto centre_red = [&](double z0, double tilt) {
    const Eigen::Vector3d f(std::sin(tilt), 0.0, std::cos(tilt));
    const Camera cam =
        make_camera(tube.offset + Eigen::Vector3d(0.3, -0.2, z0), f, Eigen::Vector3d::UnitY(), 20.0);
    return static_cast<int>(r.render(cam, 33, 33, linear).rgb[static_cast<std::size_t>(3 * (16 * 33 + 16))]);
  };
  // 255 * 100 / (1 + d^2): 252.5 at 10 mm, 63.6 at 20 mm: four times darker at twice the distance.
  EXPECT_NEAR(centre_red(tube.length - d1, 0.0), 255.0 * 100.0 / (1.0 + d1 * d1), 1.0);
  EXPECT_NEAR(centre_red(tube.length - d2, 0.0), 255.0 * 100.0 / (1.0 + d2 * d2), 1.0);
  // Tilted by 40 degrees, 4 mm from the cap: the ray runs 4 / cos(40) mm and meets the cap at
  // 40 degrees, 3.4 mm off the axis (inside the 5 mm tube).
  linear.gain = 10.0;
  const double tilt = 40.0 * std::numbers::pi / 180.0, d3 = 4.0, along = d3 / std::cos(tilt);
  EXPECT_NEAR(centre_red(tube.length - d3, tilt), 255.0 * 10.0 * std::cos(tilt) / (1.0 + along * along), 1.0);
  EXPECT_NEAR(centre_red(tube.length - d3, 0.0), 255.0 * 10.0 / (1.0 + d3 * d3), 1.0);
}

TEST(RenderTube, DepthColouringBlendsNearAndFarColours) {
  const Tube tube = far_tube();
  Renderer r(tube.mesh());
  Headlight light;
  light.colouring = Colouring::Depth;
  light.depth_range_mm = 40.0;
  const double z0 = 10.0, dist = tube.length - z0;
  const Camera cam =
      make_camera(tube.offset + Eigen::Vector3d(0.3, -0.2, z0), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY(), 40.0);
  const RgbImage img = r.render(cam, 33, 33, light);
  const double w = dist / light.depth_range_mm;
  for (std::size_t c = 0; c < 3; ++c) {
    const double a = (1 - w) * light.near_albedo[c] + w * light.far_albedo[c];
    EXPECT_NEAR(img.rgb[3 * (16 * 33 + 16) + c],
                expected_level(a, light.ambient, light.gain, light.reference_mm, light.gamma, dist, 1.0), 1);
  }
  EXPECT_EQ(headlight_pixel(light, dist, 1.0)[0], img.rgb[3 * (16 * 33 + 16)]);
}

TEST(RenderTube, ImagesAreDeterministicOverThreadsAndRuns) {
  const Tube tube = far_tube();
  const SurfaceMesh mesh = tube.mesh();
  const Camera cam = make_camera(tube.offset + Eigen::Vector3d(1.0, 0.5, 4.0), Eigen::Vector3d(0.2, 0.1, 1.0),
                                 Eigen::Vector3d::UnitY(), 100.0);
  RendererOptions one, two;
  one.threads = 1;
  two.threads = 2;
  Renderer r1(mesh, one), r2(mesh, two);
  // 250 x 170 leaves partial tiles and partial packets on both edges.
  const RgbImage a = r1.render(cam, 250, 170);
  const RgbImage b = r2.render(cam, 250, 170);
  const RgbImage c = r2.render(cam, 250, 170);
  ASSERT_EQ(a.rgb.size(), 250u * 170u * 3u);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(b.rgb, c.rgb);
  // Other packet widths cast the same rays: the same picture, up to a tie on an edge (none here).
  for (int packet : {8, 4, 1}) {
    RendererOptions o;
    o.threads = 2;
    o.packet_size = packet;
    Renderer rp(mesh, o);
    EXPECT_EQ(rp.render(cam, 250, 170).rgb, a.rgb) << "packets of " << packet;
  }
  RgbImage single;
  r1.render_single_rays(cam, 250, 170, Headlight{}, single);
  EXPECT_EQ(single.rgb, a.rgb);
}

TEST(RenderTube, ContainsTellsInsideFromOutside) {
  const Tube tube = far_tube();
  Renderer r(tube.mesh());
  EXPECT_TRUE(r.contains(tube.offset + Eigen::Vector3d(0, 0, 20)));
  EXPECT_TRUE(r.contains(tube.offset + Eigen::Vector3d(4.5, 0, 0.5)));
  EXPECT_FALSE(r.contains(tube.offset + Eigen::Vector3d(6.0, 0, 20)));
  EXPECT_FALSE(r.contains(tube.offset + Eigen::Vector3d(0, 0, 41)));
  EXPECT_FALSE(r.contains(tube.offset + Eigen::Vector3d(0, 0, -1)));
  // From outside the camera still renders: it sees the outer wall, or nothing.
  const Camera outside = make_camera(tube.offset + Eigen::Vector3d(20, 0, 20), -Eigen::Vector3d::UnitX(),
                                     Eigen::Vector3d::UnitZ(), 90.0);
  RgbImage img;
  const RenderStats s = r.render(outside, 64, 48, Headlight{}, img);
  EXPECT_GT(s.hits, 0);
  EXPECT_LT(s.hits, s.rays);
}

TEST(RenderTube, RefusesAnEmptyMeshAndBadIndices) {
  SurfaceMesh empty;
  try {
    Renderer r(empty, {}, "duct.vtp");
    FAIL() << "an empty mesh was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("duct.vtp: faces:"), std::string::npos) << e.what();
  }
  SurfaceMesh bad = Tube{}.mesh();
  bad.faces[3][1] = 99999;
  try {
    Renderer r(bad, {}, "bad.stl");
    FAIL() << "an out-of-range index was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.stl"), std::string::npos) << e.what();
  }
  RendererOptions o;
  o.packet_size = 5;
  EXPECT_THROW(Renderer(Tube{}.mesh(), o), FormatError);
}

TEST(RenderTube, RefusesBadCamerasSizesAndLights) {
  Renderer r(Tube{}.mesh());
  Camera cam = make_camera({0, 0, 10}, {0, 0, 1}, {0, 1, 0}, 90.0);
  RgbImage img;
  auto message = [&](const Camera& c, int w, int h, const Headlight& l) {
    try {
      r.render(c, w, h, l, img);
    } catch (const FormatError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message(cam, 0, 10, {}).find("image: size:"), std::string::npos);
  EXPECT_NE(message(cam, 20000, 10, {}).find("image: size:"), std::string::npos);
  Camera skew = cam;
  skew.up = Eigen::Vector3d(0, 0.6, 0.8);
  EXPECT_NE(message(skew, 10, 10, {}).find("camera: up:"), std::string::npos);
  Camera wide = cam;
  wide.fov_deg = 180.0;
  EXPECT_NE(message(wide, 10, 10, {}).find("camera: fov_deg:"), std::string::npos);
  Headlight dark;
  dark.reference_mm = 0.0;
  EXPECT_NE(message(cam, 10, 10, dark).find("light: reference_mm:"), std::string::npos);
  try {
    make_camera({0, 0, 0}, {0, 0, 1}, {0, 0, 2}, 90.0, "frame 7");
    FAIL();
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 7: up:"), std::string::npos) << e.what();
  }
}

}  // namespace
