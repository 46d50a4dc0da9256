// Phantoms against their analytic truth: curve geometry, exact wall distance, the radius seen in
// the rendered image, the truth centreline's lengths and topology, noise and bias statistics,
// determinism.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>

#include "formats/error.hpp"
#include "stages/phantom/bias_field.hpp"
#include "stages/phantom/phantom.hpp"
#include "stages/phantom/tube_curve.hpp"
#include "stages/phantom/tube_distance.hpp"

using namespace endoproto;
using Eigen::Vector3d;

namespace {

constexpr double kPi = std::numbers::pi;

PhantomParams clean(PhantomShape shape, std::int64_t n, Eigen::Vector3d spacing = {0.5, 0.5, 0.5}) {
  PhantomParams p;
  p.shape = shape;
  p.size = {n, n, n};
  p.spacing_mm = spacing;
  p.noise_sigma = 0.0;
  p.bias_amplitude = 0.0;
  return p;
}

// Trilinear interpolation at an LPS point (clamped to the grid): written here, independent of
// the library, as a reader of the image would do it.
double trilinear(const Volume& v, const Vector3d& x) {
  const ImageGeometry& g = v.geometry;
  const Vector3d c = g.index_from_world(x);
  std::int64_t i0[3];
  double f[3];
  for (int a = 0; a < 3; ++a) {
    const double ca = std::clamp(c[a], 0.0, double(g.size[a] - 1));
    i0[a] = std::min<std::int64_t>(std::int64_t(std::floor(ca)), g.size[a] - 2);
    f[a] = ca - double(i0[a]);
  }
  double s = 0.0;
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const double w = (dx ? f[0] : 1 - f[0]) * (dy ? f[1] : 1 - f[1]) * (dz ? f[2] : 1 - f[2]);
        s += w * v.value(i0[0] + dx, i0[1] + dy, i0[2] + dz);
      }
  return s;
}

double depth_in_box(const Volume& v, const Vector3d& x) {
  Vector3d lo, hi;
  v.geometry.world_bounds(lo, hi);
  return std::min((x - lo).minCoeff(), (hi - x).minCoeff());
}

double polyline_length(const CentrelineBranch& b) {
  double L = 0.0;
  for (std::size_t i = 1; i < b.points.size(); ++i) L += (b.points[i].position_mm - b.points[i - 1].position_mm).norm();
  return L;
}

// Chord-length coordinate along the branch of the polyline point nearest to q.
double chord_coordinate_of(const CentrelineBranch& b, const Vector3d& q, double& miss_mm) {
  double best = INFINITY, at = 0.0, run = 0.0;
  for (std::size_t i = 1; i < b.points.size(); ++i) {
    const Vector3d a = b.points[i - 1].position_mm, d = b.points[i].position_mm - a;
    const double u = std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
    const double e = (q - (a + u * d)).norm();
    if (e < best) { best = e; at = run + u * d.norm(); }
    run += d.norm();
  }
  miss_mm = best;
  return at;
}

struct RadiusCheck {
  int points = 0;
  double max_error_mm = 0.0;
};

// The project's truth check: from truth centreline points, rays in the plane normal to the
// tangent find where the interpolated noiseless image crosses (lumen + background) / 2; that
// distance must equal the analytic radius (times 1/sqrt(1 - k^2) for a taper of slope k, where the
// normal plane cuts the cone obliquely). Points near the border, the bifurcation, or another
// branch's wall are skipped.
RadiusCheck check_radius_in_image(const Phantom& ph, const PhantomParams& p, double taper_slope) {
  const double mid = 0.5 * (p.lumen + p.background);
  const double band = partial_volume_band_mm(p);
  RadiusCheck out;
  for (std::size_t bi = 0; bi < ph.truth.branches.size(); ++bi) {
    const auto& pts = ph.truth.branches[bi].points;
    for (std::size_t i = 0; i < pts.size(); i += 4) {
      const Vector3d c = pts[i].position_mm, t = pts[i].tangent;
      const double r = pts[i].radius_mm;
      if (depth_in_box(ph.volume, c) < 2.0 * r) continue;
      if (ph.design.bifurcation && (c - ph.design.bifurcation_mm).norm() < 2.0 * r) continue;
      bool clear = true;
      for (std::size_t bj = 0; bj < ph.truth.branches.size() && clear; ++bj) {
        if (bj == bi) continue;
        for (const auto& q : ph.truth.branches[bj].points)
          if ((c - q.position_mm).norm() - q.radius_mm - r < band + 0.5) { clear = false; break; }
      }
      if (!clear) continue;
      const Vector3d n1 = t.unitOrthogonal(), n2 = t.cross(n1);
      const double expected = r / std::sqrt(1.0 - taper_slope * taper_slope);
      for (int a = 0; a < 8; ++a) {
        const double ang = 2.0 * kPi * a / 8.0 + 0.3;
        const Vector3d u = std::cos(ang) * n1 + std::sin(ang) * n2;
        double lo = 0.5 * r, hi = r + 1.0;
        EXPECT_GT(trilinear(ph.volume, c + lo * u), mid);
        EXPECT_LT(trilinear(ph.volume, c + hi * u), mid);
        for (int it = 0; it < 50; ++it) {
          const double m = 0.5 * (lo + hi);
          (trilinear(ph.volume, c + m * u) > mid ? lo : hi) = m;
        }
        out.max_error_mm = std::max(out.max_error_mm, std::abs(0.5 * (lo + hi) - expected));
      }
      ++out.points;
    }
  }
  return out;
}

}  // namespace

// --- Analytic curves -------------------------------------------------------------------------

TEST(TubeCurve, HelixPieceIsArcLengthParametrisedWithExactDerivatives) {
  // Truth: |c'| = 1 exactly, and c', c'' agree with central differences of c (tolerance from the
  // O(h^2) difference error, h = 1e-4 mm).
  CurvePiece h;
  h.kind = CurvePiece::Kind::Helix;
  h.helix_radius_mm = 7.0;
  h.rise_mm = 12.0 / (2 * kPi);
  h.phase_rad = 0.4;
  h.length_mm = 2.0 * std::sqrt(std::pow(2 * kPi * 7.0, 2) + 144.0);
  const double hstep = 1e-4;
  for (double u = 0.01; u < h.length_mm; u += 3.7) {
    const CurveFrame f = piece_frame(h, u);
    EXPECT_NEAR(f.tangent.norm(), 1.0, 1e-14);
    const Vector3d fd1 = (piece_frame(h, u + hstep).position_mm - piece_frame(h, u - hstep).position_mm) / (2 * hstep);
    const Vector3d fd2 = (piece_frame(h, u + hstep).position_mm - 2 * f.position_mm +
                          piece_frame(h, u - hstep).position_mm) / (hstep * hstep);
    EXPECT_LT((fd1 - f.tangent).norm(), 1e-8);
    EXPECT_LT((fd2 - f.curvature).norm(), 1e-4);
  }
  // Two full turns from phase 0.4 return to the same (x, y) and rise 2 pitches.
  const Vector3d a = piece_frame(h, 0).position_mm, b = piece_frame(h, h.length_mm).position_mm;
  EXPECT_NEAR((b - a).head<2>().norm(), 0.0, 1e-9);
  EXPECT_NEAR(b.z() - a.z(), 24.0, 1e-9);
}

TEST(TubeCurve, ArcsAndLinesJoinWithContinuousTangent) {
  // Truth: an S of two opposite 60-degree arcs of radius 10 from the origin along +z ends at
  // (2 R (1 - cos 60), 0, 2 R sin 60) heading +z again; length = lines + 2 R pi/3.
  TubeCurve t(Vector3d::Zero(), Vector3d::UnitZ());
  t.append_arc(10.0, kPi / 3, Vector3d::UnitX());
  t.append_arc(10.0, kPi / 3, -Vector3d::UnitX());
  t.append_line(5.0);
  EXPECT_NEAR(t.length_mm(), 2 * 10.0 * kPi / 3 + 5.0, 1e-12);
  const Vector3d e = t.position(t.piece_start_mm(2));
  EXPECT_LT((e - Vector3d(10.0, 0.0, 2 * 10.0 * std::sin(kPi / 3))).norm(), 1e-12);
  EXPECT_LT((t.end_tangent() - Vector3d::UnitZ()).norm(), 1e-12);
  for (std::size_t p = 1; p < t.pieces().size(); ++p) {
    const double s = t.piece_start_mm(p);
    EXPECT_LT((t.tangent(s - 1e-9) - t.tangent(s + 1e-9)).norm(), 1e-8);
    EXPECT_LT((t.position(s - 1e-9) - t.position(s + 1e-9)).norm(), 1e-8);
  }
  EXPECT_NEAR(t.min_bend_radius_mm(), 10.0, 1e-12);
}

// --- Wall distance ---------------------------------------------------------------------------

TEST(TubeDistanceField, MatchesClosedFormsForCylinderTorusAndCone) {
  // Truths (exact formulas, tolerance 1e-9 mm):
  //   cylinder about z, radius 3:                 rho - 3
  //   arc (torus section) radius Rc = 12, r = 2:  sqrt((rho_xz - 12)^2 + y^2) - 2, foot inside the arc
  //   cone r(z) = 2 + k z, k = 0.1:               rho sqrt(1 - k^2) - r(z) (foot inside the segment)
  TubeCurve cyl(Vector3d(0, 0, -30), Vector3d::UnitZ());
  cyl.append_line(60.0);
  cyl.set_radius(3.0, 3.0);
  TubeCurve arc(Vector3d(0, 0, 0), Vector3d::UnitZ());  // centre (12, 0, 0), bends towards +x
  arc.append_arc(12.0, kPi / 2, Vector3d::UnitX());
  arc.set_radius(2.0, 2.0);
  TubeCurve cone(Vector3d(0, 0, -10), Vector3d::UnitZ());
  cone.append_line(20.0);
  cone.set_radius(2.0 - 0.1 * 10.0, 2.0 + 0.1 * 10.0);
  const Vector3d lo(-20, -20, -20), hi(20, 20, 20);
  const TubeDistanceField fc({cyl}, lo, hi, 5.0), fa({arc}, lo, hi, 5.0), fk({cone}, lo, hi, 5.0);
  int checked = 0;
  for (double a = 0.05; a < 2 * kPi; a += 0.37) {
    for (double rho : {0.3, 1.5, 2.9, 3.4, 5.5}) {
      const Vector3d x(rho * std::cos(a), rho * std::sin(a), 4.0 * std::sin(3 * a));
      EXPECT_NEAR(fc.signed_distance(x), rho - 3.0, 1e-9);
      // Cone: the minimiser is shifted by k rho / sqrt(1 - k^2) along z; |z| <= 4 keeps it inside.
      const double k = 0.1;
      EXPECT_NEAR(fk.signed_distance(x), rho * std::sqrt(1 - k * k) - (2.0 + k * x.z()), 1e-9);
      // Torus section: points around the arc's middle (angle pi/4 from the centre).
      const double phi = kPi / 4 + 0.3 * std::sin(a), rt = std::min(rho, 3.0) * 1.1;
      const Vector3d centre(12, 0, 0);
      const Vector3d radial(-std::cos(phi), 0, std::sin(phi));
      const Vector3d y = centre + (12.0 + rt * std::cos(a)) * radial + Vector3d(0, rt * std::sin(a), 0);
      const double rho_xz = (Vector3d(y.x(), 0, y.z()) - centre).norm();
      EXPECT_NEAR(fa.signed_distance(y), std::hypot(rho_xz - 12.0, y.y()) - 2.0, 1e-9);
      ++checked;
    }
  }
  EXPECT_GT(checked, 50);
  // Beyond the band the field reports +infinity instead of spending work.
  EXPECT_TRUE(std::isinf(fc.signed_distance(Vector3d(15, 0, 0))));
  EXPECT_TRUE(fc.surely_far(Vector3d(19, 19, 0)));
}

TEST(TubeDistanceField, BucketQueryEqualsBruteForceOnAUnionOfTubes) {
  // Truth: the exhaustive scan of every polyline segment followed by the same refinement; the
  // bucket grid must select the same minimiser (tolerance 1e-12 mm).
  PhantomParams p = clean(PhantomShape::YBifurcation, 64);
  const ImageGeometry g = phantom_geometry(p);
  const PhantomDesign d = design_phantom(p, g);
  Vector3d lo, hi;
  g.world_bounds(lo, hi);
  const TubeDistanceField f(d.tubes, lo, hi, 1.5);
  std::uint64_t state = 12345;
  auto uniform = [&] { state = state * 6364136223846793005ULL + 1442695040888963407ULL; return double(state >> 11) * 0x1.0p-53; };
  int near = 0;
  for (int n = 0; n < 4000; ++n) {
    const Vector3d x = lo + (hi - lo).cwiseProduct(Vector3d(uniform(), uniform(), uniform()));
    const TubeNearest a = f.nearest(x), b = f.nearest_brute_force(x);
    if (std::isinf(b.distance_mm)) { EXPECT_TRUE(std::isinf(a.distance_mm)); continue; }
    ++near;
    EXPECT_NEAR(a.distance_mm, b.distance_mm, 1e-12);
  }
  EXPECT_GT(near, 100);
}

// --- The radius seen in the image ------------------------------------------------------------

TEST(PhantomImage, STubeRadiusEqualsHalfLevelDistanceWithinATenthVoxel) {
  const PhantomParams p = clean(PhantomShape::STube, 96);
  const Phantom ph = make_phantom(p);
  const RadiusCheck c = check_radius_in_image(ph, p, 0.0);
  EXPECT_GT(c.points, 30);
  EXPECT_LT(c.max_error_mm, 0.1 * 0.5) << "max error " << c.max_error_mm << " mm";
}

TEST(PhantomImage, HelixRadiusEqualsHalfLevelDistanceWithinATenthVoxel) {
  const PhantomParams p = clean(PhantomShape::Helix, 96);
  const Phantom ph = make_phantom(p);
  const RadiusCheck c = check_radius_in_image(ph, p, 0.0);
  EXPECT_GT(c.points, 80);
  EXPECT_LT(c.max_error_mm, 0.1 * 0.5) << "max error " << c.max_error_mm << " mm";
}

TEST(PhantomImage, TaperRadiusEqualsHalfLevelDistanceWithinATenthVoxel) {
  PhantomParams p = clean(PhantomShape::Taper, 96);
  p.radius_mm = 5.0;
  p.radius2_mm = 2.0;
  const double k = (p.radius2_mm - p.radius_mm) / (95 * 0.5);
  const Phantom ph = make_phantom(p);
  const RadiusCheck c = check_radius_in_image(ph, p, k);
  EXPECT_GT(c.points, 20);
  EXPECT_LT(c.max_error_mm, 0.1 * 0.5) << "max error " << c.max_error_mm << " mm";
}

TEST(PhantomImage, YBifurcationRadiiEqualHalfLevelDistanceWithinATenthVoxel) {
  PhantomParams p = clean(PhantomShape::YBifurcation, 112);
  p.radius_mm = 5.0;
  p.radius2_mm = 4.0;
  p.radius3_mm = 3.0;
  const Phantom ph = make_phantom(p);
  const RadiusCheck c = check_radius_in_image(ph, p, 0.0);
  EXPECT_GT(c.points, 15);
  EXPECT_LT(c.max_error_mm, 0.1 * 0.5) << "max error " << c.max_error_mm << " mm";
}

TEST(PhantomImage, AnisotropicSTubeRadiusWithinATenthOfTheSmallestSpacing) {
  // 0.5 x 0.5 x 0.8 mm voxels: the edge sigma follows the largest spacing (0.4 mm), which keeps
  // the interpolation error along z as small as across; tolerance a tenth of the smallest side.
  const PhantomParams p = clean(PhantomShape::STube, 96, {0.5, 0.5, 0.8});
  const Phantom ph = make_phantom(p);
  const RadiusCheck c = check_radius_in_image(ph, p, 0.0);
  EXPECT_GT(c.points, 30);
  EXPECT_LT(c.max_error_mm, 0.1 * 0.5) << "max error " << c.max_error_mm << " mm";
}

TEST(PhantomImage, LumenVolumeMatchesTheCylinderForBothEdgeModels) {
  // Truth: a straight cylinder of radius r crossing the whole grid along z. Summing pv * voxel
  // volume over the grid integrates the lumen over the voxel cells (nz sz long):
  //   erfc edge:  pi (r^2 + sigma^2) nz sz   (the Gaussian blur of a disc adds pi sigma^2 exactly)
  //   hard wall:  pi r^2 nz sz               (box filter, 4^3 sub-samples per edge voxel)
  // Tolerances: 0.1% for the smooth erfc edge (grid sampling of a blurred disc); 1% for the hard
  // wall, whose 0.125 mm sub-sample lattice counts the disc's area with a lattice-point error
  // (measured 0.3%).
  for (double sigma : {-1.0, 0.0}) {
    PhantomParams p = clean(PhantomShape::Taper, 48);
    p.radius_mm = p.radius2_mm = 3.0;
    p.pv_sigma_mm = sigma;
    const Phantom ph = make_phantom(p);
    double sum = 0.0;
    const auto& v = ph.volume.as<float>();
    for (float x : v) sum += (x - p.background) / (p.lumen - p.background);
    const double voxel = 0.125, s = effective_pv_sigma_mm(p);
    const double expected = kPi * (9.0 + s * s) * 48 * 0.5;
    EXPECT_NEAR(sum * voxel / expected, 1.0, s > 0.0 ? 1e-3 : 1e-2) << "pv sigma " << s;
  }
}

TEST(PhantomImage, DuctOpeningsLieOnTheBorderAndTheBlindEndIsClosed) {
  // Truth: every open end of the analytic duct runs out through the volume border, so the truth
  // ends there (depth 0, tolerance 1e-9 mm) and the image is lumen at that border point; the blind
  // branch ends inside and the image is background one radius plus 1 mm beyond its end.
  PhantomParams p = clean(PhantomShape::YBifurcation, 112);
  p.blind_end = true;
  const Phantom ph = make_phantom(p);
  const double mid = 0.5 * (p.lumen + p.background);
  ASSERT_EQ(ph.truth.nodes.size(), 4u);
  for (int n : {0, 2}) {
    EXPECT_NEAR(depth_in_box(ph.volume, ph.truth.nodes[std::size_t(n)].position_mm), 0.0, 1e-9);
    EXPECT_GT(trilinear(ph.volume, ph.truth.nodes[std::size_t(n)].position_mm), mid);
  }
  const CentrelinePoint& tip = ph.truth.branches[2].points.back();
  EXPECT_GT(depth_in_box(ph.volume, tip.position_mm), p.radius3_mm);
  EXPECT_GT(trilinear(ph.volume, tip.position_mm), mid);
  EXPECT_LT(trilinear(ph.volume, tip.position_mm + (p.radius3_mm + 1.0) * tip.tangent), mid);
  EXPECT_GT(trilinear(ph.volume, tip.position_mm + (p.radius3_mm - 0.3) * tip.tangent), mid);
}

// --- Truth centreline ------------------------------------------------------------------------

TEST(TruthCentreline, HelixLengthIsTurnsTimesTheTurnLength) {
  // Truth: the coils from (R, 0, -n p / 2) to (R cos 2 pi n, R sin 2 pi n, n p / 2) are
  // n sqrt((2 pi R)^2 + p^2) long; measured on the truth polyline (chord lengths) and on its
  // arc_mm values, tolerance 0.1%.
  PhantomParams p = clean(PhantomShape::Helix, 96);
  p.helix_radius_mm = 8.0;
  p.helix_pitch_mm = 13.0;
  p.helix_turns = 2.25;
  const Phantom ph = make_phantom(p);
  ASSERT_EQ(ph.truth.branches.size(), 1u);
  const CentrelineBranch& b = ph.truth.branches[0];
  const double n = 2.25, R = 8.0, pitch = 13.0;
  const Vector3d start(R, 0, -0.5 * n * pitch), end(R * std::cos(2 * kPi * n), R * std::sin(2 * kPi * n), 0.5 * n * pitch);
  double miss0, miss1;
  const double c0 = chord_coordinate_of(b, start, miss0), c1 = chord_coordinate_of(b, end, miss1);
  EXPECT_LT(miss0, 1e-3);
  EXPECT_LT(miss1, 1e-3);
  const double expected = n * std::sqrt(std::pow(2 * kPi * R, 2) + pitch * pitch);
  EXPECT_NEAR((c1 - c0) / expected, 1.0, 1e-3);
  EXPECT_NEAR((b.points.back().arc_mm - b.points.front().arc_mm) / polyline_length(b), 1.0, 1e-3);
  EXPECT_EQ(b.points.front().arc_mm, 0.0);
  for (const auto& q : b.points) EXPECT_NEAR(q.radius_mm, p.radius_mm, 1e-12);
}

TEST(TruthCentreline, STubeAndTaperLengthsRadiiAndTangents) {
  // Truths: the S inside the volume is 2 Rb a (arcs) + 2 hz - 2 Rb sin a (leads along z) long;
  // the taper runs 2 hz along z with radius r0 at -hz and r1 at +hz, linear in z. Tolerances:
  // 0.1% on lengths, 1e-9 mm on radii and end positions; tangents are unit (1e-12) and agree
  // with the polyline's chord directions (1e-4).
  {
    PhantomParams p = clean(PhantomShape::STube, 96);
    p.bend_radius_mm = 14.0;
    p.bend_angle_deg = 50.0;
    const Phantom ph = make_phantom(p);
    const double a = 50.0 * kPi / 180.0, hz = 0.5 * 95 * 0.5;
    const double expected = 2 * 14.0 * a + 2 * hz - 2 * 14.0 * std::sin(a);
    const CentrelineBranch& b = ph.truth.branches.at(0);
    EXPECT_NEAR(b.points.back().arc_mm / expected, 1.0, 1e-3);
    EXPECT_NEAR(polyline_length(b) / expected, 1.0, 1e-3);
    EXPECT_NEAR(b.points.front().position_mm.z(), -hz, 1e-9);
    EXPECT_NEAR(b.points.back().position_mm.z(), hz, 1e-9);
    for (std::size_t i = 1; i + 1 < b.points.size(); ++i) {
      EXPECT_NEAR(b.points[i].tangent.norm(), 1.0, 1e-12);
      const Vector3d chord = (b.points[i + 1].position_mm - b.points[i - 1].position_mm).normalized();
      EXPECT_GT(b.points[i].tangent.dot(chord), 1.0 - 1e-4);
      EXPECT_LE((b.points[i].position_mm - b.points[i - 1].position_mm).norm(), p.truth_step_mm + 1e-9);
    }
  }
  {
    PhantomParams p = clean(PhantomShape::Taper, 64);
    p.radius_mm = 4.0;
    p.radius2_mm = 2.5;
    const Phantom ph = make_phantom(p);
    const double hz = 0.5 * 63 * 0.5;
    const CentrelineBranch& b = ph.truth.branches.at(0);
    EXPECT_NEAR(b.points.back().arc_mm, 2 * hz, 1e-9);
    for (const auto& q : b.points) {
      const double r = 4.0 + (2.5 - 4.0) * (q.position_mm.z() + hz) / (2 * hz);
      EXPECT_NEAR(q.radius_mm, r, 1e-9);
      EXPECT_NEAR(q.position_mm.head<2>().norm(), 0.0, 1e-12);
    }
  }
}

TEST(TruthCentreline, YHasThreeBranchesAndFourNodesMeetingAtTheBifurcation) {
  // Truth: trunk from (0, 0, -hz) to the bifurcation (0, 0, 0); each branch is an arc (Rb, a)
  // then a straight line at angle a to z until it leaves the volume, so its length is
  // Rb a + min((hx - Rb (1 - cos a)) / sin a, (hz - Rb sin a) / cos a). Tolerance 0.1%.
  PhantomParams p = clean(PhantomShape::YBifurcation, 96);
  p.bend_radius_mm = 12.0;
  p.bend_angle_deg = 40.0;
  const Phantom ph = make_phantom(p);
  const Centreline& c = ph.truth;
  ASSERT_EQ(c.nodes.size(), 4u);
  ASSERT_EQ(c.branches.size(), 3u);
  EXPECT_EQ(c.nodes[0].kind, NodeKind::Source);
  EXPECT_EQ(c.nodes[1].kind, NodeKind::Bifurcation);
  EXPECT_EQ(c.nodes[2].kind, NodeKind::End);
  EXPECT_EQ(c.nodes[3].kind, NodeKind::End);
  EXPECT_EQ(c.branches[0].start_node, 0);
  EXPECT_EQ(c.branches[0].end_node, 1);
  EXPECT_EQ(c.branches[1].start_node, 1);
  EXPECT_EQ(c.branches[1].end_node, 2);
  EXPECT_EQ(c.branches[2].start_node, 1);
  EXPECT_EQ(c.branches[2].end_node, 3);
  const double h = 0.5 * 95 * 0.5, a = 40.0 * kPi / 180.0, Rb = 12.0;
  EXPECT_LT(c.nodes[1].position_mm.norm(), 1e-12);
  EXPECT_NEAR(c.branches[0].points.back().arc_mm, h, 1e-9);
  const double straight = std::min((h - Rb * (1 - std::cos(a))) / std::sin(a), (h - Rb * std::sin(a)) / std::cos(a));
  const double radii[3] = {p.radius_mm, p.radius2_mm, p.radius3_mm};
  for (int bi = 0; bi < 3; ++bi) {
    const CentrelineBranch& b = c.branches[std::size_t(bi)];
    EXPECT_LT((b.points.front().position_mm - c.nodes[std::size_t(b.start_node)].position_mm).norm(), 1e-12);
    EXPECT_LT((b.points.back().position_mm - c.nodes[std::size_t(b.end_node)].position_mm).norm(), 1e-12);
    for (const auto& q : b.points) EXPECT_NEAR(q.radius_mm, radii[bi], 1e-12);
    if (bi == 0) continue;
    EXPECT_NEAR(b.points.front().arc_mm, c.branches[0].points.back().arc_mm, 1e-12);
    EXPECT_NEAR((b.points.back().arc_mm - b.points.front().arc_mm) / (Rb * a + straight), 1.0, 1e-3);
    EXPECT_NEAR(polyline_length(b) / (Rb * a + straight), 1.0, 1e-3);
    // Branch 1 turns towards +x, branch 2 towards -x, mirror images of each other.
    EXPECT_GT(b.points.back().position_mm.x() * (bi == 1 ? 1 : -1), 0.0);
  }
  EXPECT_LT((c.nodes[2].position_mm - Vector3d(-c.nodes[3].position_mm.x(), 0, c.nodes[3].position_mm.z())).norm(), 1e-9);
}

// --- Noise, bias, determinism ----------------------------------------------------------------

TEST(PhantomNoise, SameSeedSameBytesAnyThreadCountOtherSeedOtherNoise) {
  // Truth: the noise is a function of (seed, voxel index) only.
  PhantomParams p = clean(PhantomShape::Helix, 64);
  p.radius_mm = 2.5;
  p.noise_sigma = 20.0;
  p.bias_amplitude = 0.2;
  p.threads = 1;
  const Phantom a = make_phantom(p);
  p.threads = 3;
  const Phantom b = make_phantom(p);
  const auto& va = a.volume.as<float>();
  const auto& vb = b.volume.as<float>();
  ASSERT_EQ(va.size(), vb.size());
  EXPECT_EQ(std::memcmp(va.data(), vb.data(), va.size() * sizeof(float)), 0);
  p.seed = 2;
  const Phantom c = make_phantom(p);
  const auto& vc = c.volume.as<float>();
  std::size_t differ = 0;
  for (std::size_t i = 0; i < va.size(); ++i) differ += va[i] != vc[i];
  EXPECT_GT(double(differ), 0.99 * double(va.size()));
}

TEST(PhantomNoise, GaussianAndRicianBackgroundStatistics) {
  // Truth: background voxels (noiseless value exactly `background`) carry noise of the requested
  // sigma: Gaussian mean 0 (within 5 standard errors) and std within 5% of sigma; Rician
  // magnitude M of (A + n1, n2) has E[M^2] = A^2 + 2 sigma^2 (within 1%).
  PhantomParams p = clean(PhantomShape::STube, 64);
  p.radius_mm = 3.0;
  const Phantom ref = make_phantom(p);
  const auto& clean_v = ref.volume.as<float>();
  p.noise_sigma = 25.0;
  const Phantom noisy = make_phantom(p);
  p.noise_model = NoiseModel::Rician;
  const Phantom rician = make_phantom(p);
  double s1 = 0, s2 = 0, m2 = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < clean_v.size(); ++i) {
    if (clean_v[i] != float(p.background)) continue;
    const double e = noisy.volume.as<float>()[i] - p.background;
    s1 += e;
    s2 += e * e;
    m2 += std::pow(double(rician.volume.as<float>()[i]), 2);
    ++n;
  }
  ASSERT_GT(n, 100000u);
  const double mean = s1 / double(n), sd = std::sqrt(s2 / double(n) - mean * mean);
  EXPECT_LT(std::abs(mean), 5.0 * 25.0 / std::sqrt(double(n)));
  EXPECT_NEAR(sd / 25.0, 1.0, 0.05);
  EXPECT_NEAR((m2 / double(n)) / (100.0 * 100.0 + 2 * 25.0 * 25.0), 1.0, 0.01);
}

TEST(PhantomBias, StaysWithinItsAmplitudeAndIsNotTrivial) {
  // Truth: the bias is multiplicative, so biased / unbiased noiseless images give the factor,
  // which must lie in [1 - A, 1 + A] (1e-6 for float32 rounding) and reach at least A / 4 away
  // from 1 somewhere (a random second-order polynomial over the whole box).
  PhantomParams p = clean(PhantomShape::Taper, 48);
  const Phantom flat = make_phantom(p);
  p.bias_amplitude = 0.2;
  const Phantom biased = make_phantom(p);
  double lo = INFINITY, hi = -INFINITY;
  const auto& a = flat.volume.as<float>();
  const auto& b = biased.volume.as<float>();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double f = double(b[i]) / double(a[i]);
    lo = std::min(lo, f);
    hi = std::max(hi, f);
  }
  EXPECT_GE(lo, 0.8 - 1e-6);
  EXPECT_LE(hi, 1.2 + 1e-6);
  EXPECT_GT(std::max(1.0 - lo, hi - 1.0), 0.05);
  // The factor is a smooth polynomial: bounded by its amplitude at the box corners too.
  const BiasField field(0.2, 7, Vector3d(-1, -1, -1), Vector3d(1, 1, 1));
  for (int c = 0; c < 8; ++c) {
    const double f = field.factor(Vector3d(c & 1 ? 1 : -1, c & 2 ? 1 : -1, c & 4 ? 1 : -1));
    EXPECT_GE(f, 0.8 - 1e-12);
    EXPECT_LE(f, 1.2 + 1e-12);
  }
}

TEST(PhantomVolume, UInt16IsTheRoundedClampedFloat32) {
  // Truth: the same phantom in float32, rounded to nearest and clamped to 0..65535 (exact).
  PhantomParams p = clean(PhantomShape::Taper, 32);
  p.radius_mm = 3.0;
  p.radius2_mm = 2.0;
  p.noise_sigma = 150.0;  // drives some background voxels below 0
  const Phantom f = make_phantom(p);
  p.pixel_type = PixelType::UInt16;
  const Phantom u = make_phantom(p);
  ASSERT_EQ(u.volume.pixel_type(), PixelType::UInt16);
  const auto& vf = f.volume.as<float>();
  const auto& vu = u.volume.as<std::uint16_t>();
  std::size_t clamped = 0;
  for (std::size_t i = 0; i < vf.size(); ++i) {
    EXPECT_EQ(double(vu[i]), std::clamp(std::round(double(vf[i])), 0.0, 65535.0));
    clamped += vf[i] < 0.0f;
  }
  EXPECT_GT(clamped, 0u);
}

TEST(PhantomVolume, GeometryIsCentredOnTheOriginWithIdentityDirection) {
  // Truth: origin = -(n - 1) / 2 * spacing on every axis, so the centre of the grid is (0, 0, 0).
  PhantomParams p = clean(PhantomShape::Taper, 40, {0.5, 0.6, 0.8});
  p.size = {40, 50, 30};
  const Phantom ph = make_phantom(p);
  const ImageGeometry& g = ph.volume.geometry;
  EXPECT_EQ(g.size, p.size);
  EXPECT_LT((g.origin_mm - Vector3d(-39 * 0.25, -49 * 0.3, -29 * 0.4)).norm(), 1e-12);
  EXPECT_TRUE(g.direction.isIdentity(0.0));
  EXPECT_LT(g.world_from_index(Vector3d(19.5, 24.5, 14.5)).norm(), 1e-12);
}

// --- Refused parameters ----------------------------------------------------------------------

TEST(PhantomParams, RefusedValuesNameTheirField) {
  auto message = [](const PhantomParams& p) -> std::string {
    try {
      make_phantom(p);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  };
  PhantomParams p = clean(PhantomShape::STube, 32);
  p.radius_mm = -1;
  EXPECT_EQ(message(p).rfind("radius:", 0), 0u) << message(p);
  p = clean(PhantomShape::STube, 32);
  p.bias_amplitude = 1.5;
  EXPECT_EQ(message(p).rfind("bias:", 0), 0u) << message(p);
  p = clean(PhantomShape::STube, 32);
  p.spacing_mm.y() = std::nan("");
  EXPECT_EQ(message(p).rfind("spacing:", 0), 0u) << message(p);
  p = clean(PhantomShape::STube, 32);
  p.radius_mm = 6;  // a 15.5 mm volume has no room for bends of 1.5 radii
  EXPECT_EQ(message(p).rfind("bend-radius:", 0), 0u) << message(p);
  p.radius_mm = 9;  // wider than the volume
  EXPECT_EQ(message(p).rfind("radius:", 0), 0u) << message(p);
  p = clean(PhantomShape::Helix, 96);
  p.helix_pitch_mm = 7;  // coils of radius 4 closer than 2 (r + band)
  EXPECT_EQ(message(p).rfind("pitch:", 0), 0u) << message(p);
  p = clean(PhantomShape::Taper, 32);
  p.radius2_mm = 7.5;  // slope 0.23 mm/mm
  EXPECT_EQ(message(p).rfind("radius2:", 0), 0u) << message(p);
  p = clean(PhantomShape::STube, 32);
  p.size = {4096, 4096, 4096};  // 2^36 voxels, beyond ReadLimits
  EXPECT_THROW(make_phantom(p), FormatError);
  EXPECT_NE(message(p).find("size"), std::string::npos) << message(p);
  p = clean(PhantomShape::STube, 32);
  p.pixel_type = PixelType::Int16;
  EXPECT_EQ(message(p).rfind("type:", 0), 0u) << message(p);
}
