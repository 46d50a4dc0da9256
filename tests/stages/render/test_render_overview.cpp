// The overview picture against analytic truths: a curved, tapering duct phantom (a quarter torus
// whose lumen radius grows linearly along its centreline) seen from outside in an orthographic
// view. The centreline's tubes must cover the pixels where the exact projection of the analytic
// centreline falls, and nothing a pixel beyond their edge; the value read at a pixel must be the
// analytic radius there; the colour there must be the colour scale's for that radius (exactly where
// the wall is cut away, through the front wall's compositing otherwise). The chain drawn at a
// sample must put link j where link_poses says, coloured by its force.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "formats/error.hpp"
#include "render_test_support.hpp"
#include "stages/render/colour_scale.hpp"
#include "stages/render/overview.hpp"
#include "stages/render/overview_scene.hpp"

using namespace endoproto;
using namespace endoproto::render;

namespace {

constexpr double kPi = std::numbers::pi;

// Quarter torus in the x-z plane (LPS mm, far from the origin as patient coordinates are): the
// centreline c(s) = centre + R (cos phi, 0, sin phi), phi = s / R in [0, pi / 2], lumen radius
// r(s) = r0 + (r1 - r0) s / L. Closed by flat caps at both ends; wound with outward normals.
struct TaperArc {
  Eigen::Vector3d centre{-150.0, 40.0, 60.0};
  double R = 30.0, r0 = 3.0, r1 = 6.0;
  int rings = 181, sides = 64;

  double length() const { return R * kPi / 2; }
  Eigen::Vector3d point(double s) const {
    const double phi = s / R;
    return centre + R * Eigen::Vector3d(std::cos(phi), 0.0, std::sin(phi));
  }
  Eigen::Vector3d tangent(double s) const {
    const double phi = s / R;
    return {-std::sin(phi), 0.0, std::cos(phi)};
  }
  double radius(double s) const { return r0 + (r1 - r0) * s / length(); }

  SurfaceMesh mesh() const {
    SurfaceMesh m;
    for (int k = 0; k < rings; ++k) {
      const double s = length() * k / (rings - 1), phi = s / R;
      const Eigen::Vector3d radial(std::cos(phi), 0.0, std::sin(phi)), y = Eigen::Vector3d::UnitY();
      for (int i = 0; i < sides; ++i) {
        const double a = 2 * kPi * i / sides;
        m.vertices.push_back(point(s) + radius(s) * (std::cos(a) * radial + std::sin(a) * y));
      }
    }
    auto v = [&](int k, int i) { return static_cast<std::int32_t>(k * sides + (i % sides)); };
    for (int k = 0; k + 1 < rings; ++k)
      for (int i = 0; i < sides; ++i) {
        m.faces.push_back({v(k, i), v(k + 1, i), v(k + 1, i + 1)});
        m.faces.push_back({v(k, i), v(k + 1, i + 1), v(k, i + 1)});
      }
    const auto c0 = static_cast<std::int32_t>(m.vertices.size());
    m.vertices.push_back(point(0.0));
    const auto c1 = static_cast<std::int32_t>(m.vertices.size());
    m.vertices.push_back(point(length()));
    for (int i = 0; i < sides; ++i) {
      m.faces.push_back({c0, v(0, i + 1), v(0, i)});
      m.faces.push_back({c1, v(rings - 1, i), v(rings - 1, i + 1)});
    }
    return m;
  }

  Centreline centreline(int points) const {
    Centreline c;
    CentrelineBranch b;
    for (int i = 0; i < points; ++i) {
      const double s = length() * i / (points - 1);
      CentrelinePoint p;
      p.position_mm = point(s);
      p.radius_mm = radius(s);
      p.arc_mm = s;
      p.tangent = tangent(s);
      b.points.push_back(p);
    }
    b.start_node = 0;
    b.end_node = 1;
    c.branches.push_back(b);
    CentrelineNode src, end;
    src.position_mm = point(0.0);
    src.kind = NodeKind::Source;
    end.position_mm = point(length());
    end.kind = NodeKind::End;
    c.nodes = {src, end};
    return c;
  }
};

std::size_t at(const OrthoView& v, int px, int py) {
  return static_cast<std::size_t>(py) * static_cast<std::size_t>(v.width) + static_cast<std::size_t>(px);
}

TEST(RenderOverview, FitsTheBoxInsideTheMarginFromEverySide) {
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-180, 20, 40), Eigen::Vector3d(-120, 35, 110));
  for (const char* name : {"anterior", "posterior", "left", "right", "superior", "inferior"}) {
    const OrthoView v = fit_ortho_view(box, *parse_view_side(name), 400, 300, 0.05);
    // right, down, forward: orthonormal, right = forward x up.
    EXPECT_NEAR(v.right.dot(v.down), 0.0, 1e-15) << name;
    EXPECT_LT((v.right - v.forward.cross(-v.down)).norm(), 1e-15) << name;
    double lo_x = 1e9, hi_x = -1e9, lo_y = 1e9, hi_y = -1e9;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector2d p = v.project(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(k)));
      lo_x = std::min(lo_x, p.x());
      hi_x = std::max(hi_x, p.x());
      lo_y = std::min(lo_y, p.y());
      hi_y = std::max(hi_y, p.y());
    }
    // 15 pixels of margin (5 % of 300) on the limiting side, centred on both.
    EXPECT_GE(lo_x, 15.0 - 1e-9) << name;
    EXPECT_LE(hi_x, 385.0 + 1e-9) << name;
    EXPECT_GE(lo_y, 15.0 - 1e-9) << name;
    EXPECT_LE(hi_y, 285.0 + 1e-9) << name;
    EXPECT_NEAR(lo_x + hi_x, 400.0, 1e-9) << name;
    EXPECT_NEAR(lo_y + hi_y, 300.0, 1e-9) << name;
    EXPECT_TRUE(std::abs(lo_x - 15.0) < 1e-9 || std::abs(lo_y - 15.0) < 1e-9) << name;
  }
  // From the front the patient's left (+x) is on the image's right, superior (+z) up.
  const OrthoView front = fit_ortho_view(box, ViewSide::Anterior, 400, 300);
  EXPECT_GT(front.project(box.center() + Eigen::Vector3d::UnitX()).x(), 200.0);
  EXPECT_LT(front.project(box.center() + Eigen::Vector3d::UnitZ()).y(), 150.0);
  EXPECT_FALSE(parse_view_side("front").has_value());
  // The widest view looks along the thinnest extent: y here (15 mm), x and z in the others.
  EXPECT_EQ(widest_view_side(box), ViewSide::Anterior);
  EXPECT_EQ(widest_view_side(Eigen::AlignedBox3d(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(5, 40, 50))), ViewSide::Left);
  EXPECT_EQ(widest_view_side(Eigen::AlignedBox3d(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(130, 340, 50))),
            ViewSide::Superior);
}

TEST(RenderOverview, ColourScaleMapsValuesOntoTheMapLinearly) {
  const ColourScale s{ColourMap::Viridis, 2.0, 6.0};
  using C = std::array<std::uint8_t, 3>;
  // matplotlib's viridis at 0, 1/2, 1 (and plasma at 0 and 1).
  EXPECT_EQ(scale_colour(s, 2.0), (C{68, 1, 84}));
  EXPECT_EQ(scale_colour(s, 4.0), (C{33, 145, 140}));
  EXPECT_EQ(scale_colour(s, 6.0), (C{253, 231, 37}));
  EXPECT_EQ(scale_colour(s, 1.0), scale_colour(s, 2.0));  // clamped
  EXPECT_EQ(scale_colour(s, 9.0), scale_colour(s, 6.0));
  EXPECT_EQ(map_colour(ColourMap::Plasma, 0.0), (C{13, 8, 135}));
  EXPECT_EQ(map_colour(ColourMap::Plasma, 1.0), (C{240, 249, 33}));
  EXPECT_DOUBLE_EQ(scale_fraction(s, 3.0), 0.25);
  // Half-way between two table entries (1/32 of the way up): their rounded mean.
  EXPECT_EQ(map_colour(ColourMap::Viridis, 1.0 / 32.0), (C{70, 13, 95}));
  EXPECT_THROW(validate_colour_scale({ColourMap::Viridis, 3.0, 3.0}), FormatError);
}

struct Rendered {
  TaperArc arc;
  OrthoView view;
  ColourScale scale;
  double tube_r = 0.0;
  OverviewImage img;
};

Rendered render_arc(double wall_opacity_facing, double wall_opacity_grazing, int threads = 2) {
  Rendered r;
  const Centreline cl = r.arc.centreline(91);
  const SurfaceMesh mesh = r.arc.mesh();
  r.view = fit_ortho_view(scene_box(mesh, {}), ViewSide::Anterior, 320, 320);
  r.tube_r = default_centreline_tube_radius(cl, r.view.mm_per_pixel);
  const std::vector<TubeSegment> tubes = centreline_tubes(cl, r.tube_r);
  const auto [lo, hi] = radius_range(cl);
  r.scale = {ColourMap::Viridis, lo, hi};
  OverviewStyle style;
  style.opacity_facing = wall_opacity_facing;
  style.opacity_grazing = wall_opacity_grazing;
  render_overview(mesh, tubes, r.view, r.scale, style, r.img, threads);
  return r;
}

TEST(RenderOverview, CentrelineTubesCoverTheAnalyticProjection) {
  const Rendered r = render_arc(OverviewStyle{}.opacity_facing, OverviewStyle{}.opacity_grazing);
  const OrthoView& v = r.view;
  // The phantom spans 72 mm across 290 pixels: ~0.25 mm per pixel, tubes of ~0.9 mm radius.
  ASSERT_GT(r.tube_r / v.mm_per_pixel, 3.0);
  int checked = 0;
  for (int k = 1; k < 200; ++k) {
    const double s = r.arc.length() * k / 200.0;
    const Eigen::Vector2d p = v.project(r.arc.point(s));
    const int px = static_cast<int>(std::floor(p.x())), py = static_cast<int>(std::floor(p.y()));
    ASSERT_EQ(r.img.object[at(v, px, py)], 0) << "s = " << s;
    // The value at the pixel's centre, whose point on the axis is within half a pixel's diagonal
    // of s: the radius changes by (r1 - r0) / L per mm there.
    const double slope = (r.arc.r1 - r.arc.r0) / r.arc.length();
    EXPECT_NEAR(r.img.value[at(v, px, py)], r.arc.radius(s), 0.71 * v.mm_per_pixel * slope + 1e-5) << "s = " << s;
    // Across the tube, in the picture's plane (the arc's normal there is its radial direction):
    // inside up to a pixel short of the tube's edge, nothing a pixel and a half beyond it.
    const Eigen::Vector3d radial = (r.arc.point(s) - r.arc.centre).normalized();
    for (double side : {-1.0, 1.0}) {
      const Eigen::Vector2d in = v.project(r.arc.point(s) + side * (r.tube_r - v.mm_per_pixel) * radial);
      const Eigen::Vector2d out = v.project(r.arc.point(s) + side * (r.tube_r + 1.5 * v.mm_per_pixel) * radial);
      EXPECT_EQ(r.img.object[at(v, int(std::floor(in.x())), int(std::floor(in.y())))], 0) << "s = " << s;
      // Near the rounded ends the tube continues along the axis: check the sides only away from them.
      if (s > r.tube_r + 1.0 && s < r.arc.length() - r.tube_r - 1.0) {
        EXPECT_EQ(r.img.object[at(v, int(std::floor(out.x())), int(std::floor(out.y())))], -1) << "s = " << s;
      }
    }
    ++checked;
  }
  EXPECT_EQ(checked, 199);
  // Outside the duct's silhouette the background shows; far from the arc no tube is met.
  EXPECT_EQ(r.img.object[at(v, 2, 2)], -1);
  const std::uint8_t* corner = r.img.image.rgb.data() + 3 * at(v, 2, 2);
  EXPECT_EQ(corner[0], 255);
  EXPECT_EQ(corner[1], 255);
  EXPECT_EQ(corner[2], 255);
}

TEST(RenderOverview, ColourAtTheTubeAxisIsTheScalesColourOfItsRadius) {
  // Wall cut away: the axis pixel faces the viewer, so it shows the scale's colour exactly (the
  // shading at |cos| >= 0.99 there is within 1 % of full; the value within half a pixel).
  const Rendered cut = render_arc(0.0, 0.0);
  // Through the wall: one front wall layer, seen face on where it crosses the axis (the duct's
  // front point above the centreline), of opacity opacity_facing and |cos| ~ 1.
  const OverviewStyle style;
  const Rendered glass = render_arc(style.opacity_facing, style.opacity_grazing);
  const OrthoView& v = cut.view;
  for (int k = 5; k < 200; k += 10) {
    const double s = cut.arc.length() * k / 200.0;
    const Eigen::Vector2d p = v.project(cut.arc.point(s));
    const std::size_t i = at(v, static_cast<int>(std::floor(p.x())), static_cast<int>(std::floor(p.y())));
    const auto want = scale_colour(cut.scale, cut.arc.radius(s));
    const std::uint8_t* got = cut.img.image.rgb.data() + 3 * i;
    const std::uint8_t* through = glass.img.image.rgb.data() + 3 * i;
    for (std::size_t c = 0; c < 3; ++c) {
      EXPECT_NEAR(got[c], want[c], 3.0) << "s = " << s << " channel " << c;
      const double a = style.opacity_facing;
      const double composite = a * style.wall_rgb[c] + (1.0 - a) * want[c];
      EXPECT_NEAR(through[c], composite, 4.0) << "s = " << s << " channel " << c;
    }
  }
  // The same bytes whatever the thread count.
  const Rendered one = render_arc(0.0, 0.0, 1);
  EXPECT_EQ(one.img.image.rgb, cut.img.image.rgb);
}

TEST(RenderOverview, ChainLinksLieWhereTheirPosesSayColouredByTheirForce) {
  // A straight duct along +z (the tube fixture), the chain entering at its bottom, bent a little.
  render::testing::Tube duct;
  duct.radius = 6.0;
  duct.length = 80.0;
  duct.offset = Eigen::Vector3d(-150.0, 30.0, 20.0);
  ChainDesign d;
  d.links.lengths_mm = {10, 10, 10, 10};
  d.links.diameter_mm = 3.0;
  const DuctEntryPose entry{duct.offset + Eigen::Vector3d(0, 0, 2.0), Eigen::Vector3d::UnitZ()};
  ChainTrajectory t;
  t.links = 4;
  const double a0[4] = {0, 0, 0, 0}, f0[4] = {0, 0, 0, 0};
  const double a1[4] = {0, 8, 0, 8}, f1[4] = {0.0, 0.05, 0.2, 0.4};
  t.append(0.0, 0.0, a0, f0);
  t.append(1.0, 45.0, a1, f1);
  EXPECT_EQ(nearest_sample(t, 0.4), 0u);
  EXPECT_EQ(nearest_sample(t, 0.5), 0u);
  EXPECT_EQ(nearest_sample(t, 0.6), 1u);
  EXPECT_EQ(nearest_sample(t, 7.5), 1u);  // after the end: the final state
  EXPECT_THROW(nearest_sample(t, -0.5), FormatError);
  EXPECT_DOUBLE_EQ(max_contact_force(t), 0.4);

  const std::vector<TubeSegment> tubes = chain_tubes(t, d, entry, 1);
  ASSERT_EQ(tubes.size(), 4u);
  const std::vector<LinkPose> poses = link_poses(d, entry, 45.0, a1);
  // The straight part: link 1 from source - 40 + 45 along z.
  EXPECT_LT((tubes[0].a_mm - (entry.source_mm + 5.0 * Eigen::Vector3d::UnitZ())).norm(), 1e-12);
  EXPECT_LT((tubes[0].b_mm - (entry.source_mm + 15.0 * Eigen::Vector3d::UnitZ())).norm(), 1e-12);

  const ColourScale scale{ColourMap::Plasma, 0.0, 0.4};
  OverviewStyle style;
  // Joints alternate x, y: joint 2 and 4 turn about y, so the chain bends in the x-z plane, which
  // the anterior view shows undistorted.
  const OrthoView v = fit_ortho_view(scene_box(duct.mesh(), tubes), ViewSide::Anterior, 240, 320);
  OverviewImage img;
  render_overview(duct.mesh(), tubes, v, scale, style, img, 2);
  for (std::size_t j = 0; j < 4; ++j) {
    EXPECT_LT((tubes[j].a_mm - poses[j].proximal_mm).norm(), 1e-12);
    EXPECT_LT((tubes[j].b_mm - poses[j].distal_mm).norm(), 1e-12);
    EXPECT_EQ(tubes[j].radius_a_mm, 1.5);
    const Eigen::Vector2d p = v.project(0.5 * (poses[j].proximal_mm + poses[j].distal_mm));
    const std::size_t i = at(v, static_cast<int>(std::floor(p.x())), static_cast<int>(std::floor(p.y())));
    EXPECT_EQ(img.object[i], static_cast<int>(j + 1)) << "link " << j + 1;
    EXPECT_FLOAT_EQ(img.value[i], static_cast<float>(f1[j])) << "link " << j + 1;
  }
}

TEST(RenderOverview, RefusesInvalidTubesStylesAndScales) {
  const render::testing::Tube duct;
  const OrthoView v = fit_ortho_view(scene_box(duct.mesh(), {}), ViewSide::Left, 64, 64);
  OverviewImage img;
  TubeSegment bad;
  bad.b_mm = Eigen::Vector3d(1, 0, 0);
  bad.radius_a_mm = 1.0;
  bad.radius_b_mm = 0.0;
  try {
    render_overview(duct.mesh(), {bad}, v, {}, {}, img, 1, "case");
    ADD_FAILURE() << "a tube of radius 0 was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("case: tubes[0]"), std::string::npos) << e.what();
  }
  OverviewStyle style;
  style.opacity_facing = 1.5;
  EXPECT_THROW(render_overview(duct.mesh(), {}, v, {}, style, img, 1), FormatError);
  EXPECT_THROW(render_overview(duct.mesh(), {}, v, {ColourMap::Viridis, 1.0, 0.0}, {}, img, 1), FormatError);
  EXPECT_THROW(centreline_tubes(Centreline{}, 0.0), FormatError);
  EXPECT_THROW(fit_ortho_view(Eigen::AlignedBox3d(), ViewSide::Left, 64, 64), FormatError);
}

}  // namespace
