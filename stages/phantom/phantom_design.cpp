#include "stages/phantom/phantom_design.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

namespace endoproto {

namespace {

std::string num(double v) {
  std::ostringstream o;
  o.precision(4);
  o << v;
  return o.str();
}

[[noreturn]] void bad(const char* field, const std::string& what) {
  throw std::invalid_argument(std::string(field) + ": " + what);
}

bool inside_box(const Eigen::Vector3d& x, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  constexpr double eps = 1e-11;  // border points computed in floating point count as inside
  return (x.array() >= lo.array() - eps).all() && (x.array() <= hi.array() + eps).all();
}

double distance_to_box(const Eigen::Vector3d& x, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return (lo - x).cwiseMax(x - hi).cwiseMax(0.0).norm();
}

// Distance from an inside point to the nearest face of the box.
double depth_in_box(const Eigen::Vector3d& x, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  return std::min((x - lo).minCoeff(), (hi - x).minCoeff());
}

// Arc length along a ray from an inside point until it leaves the box.
double exit_length(const Eigen::Vector3d& p, const Eigen::Vector3d& d, const Eigen::Vector3d& lo,
                   const Eigen::Vector3d& hi) {
  double u = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (d[a] > 1e-12) u = std::min(u, (hi[a] - p[a]) / d[a]);
    if (d[a] < -1e-12) u = std::min(u, (lo[a] - p[a]) / d[a]);
  }
  return u;
}

double degrees_or(double deg, double fallback_deg) {
  return (deg > 0.0 ? deg : fallback_deg) * std::numbers::pi / 180.0;
}

void require_bend(const char* field, double bend_radius, double tube_radius, bool automatic) {
  if (bend_radius < 1.5 * tube_radius)
    bad(field, std::string(automatic ? "the automatic bend radius " : "bend radius ") + num(bend_radius) +
                   " mm is below 1.5 tube radii (" + num(1.5 * tube_radius) +
                   " mm): use a larger --size or a smaller --radius");
}

}  // namespace

void tube_inside_interval(const TubeCurve& tube, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                          double& s_in, double& s_out) {
  const double L = tube.length_mm();
  const auto n = static_cast<std::int64_t>(std::ceil(L / std::max(0.05, L / 1e5))) + 1;
  auto at = [&](std::int64_t i) { return L * double(i) / double(n); };
  auto in = [&](double s) { return inside_box(tube.position(s), lo, hi); };
  // Crossing between an inside and an outside parameter, by bisection on the analytic curve.
  auto crossing = [&](double s_inside, double s_outside) {
    for (int it = 0; it < 80 && std::abs(s_outside - s_inside) > 1e-10; ++it) {
      const double m = 0.5 * (s_inside + s_outside);
      (in(m) ? s_inside : s_outside) = m;
    }
    return s_inside;
  };
  int intervals = 0;
  bool prev = in(0.0);
  if (prev) { s_in = 0.0; intervals = 1; }
  for (std::int64_t i = 1; i <= n; ++i) {
    const bool cur = in(at(i));
    if (cur && !prev) {
      ++intervals;
      s_in = crossing(at(i), at(i - 1));
    }
    if (!cur && prev) s_out = crossing(at(i - 1), at(i));
    prev = cur;
  }
  if (prev) s_out = L;
  if (intervals == 0) bad("size", "the duct does not pass through the volume");
  if (intervals > 1) bad("size", "the duct leaves and re-enters the volume: change the shape parameters");
}

PhantomDesign design_phantom(const PhantomParams& p, const ImageGeometry& g) {
  Eigen::Vector3d lo, hi;
  g.world_bounds(lo, hi);
  const Eigen::Vector3d h = 0.5 * (hi - lo);
  const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ(), ex = Eigen::Vector3d::UnitX();
  const double band = partial_volume_band_mm(p);
  double rmax = p.radius_mm;
  if (p.shape == PhantomShape::Taper) rmax = std::max(p.radius_mm, p.radius2_mm);
  if (p.shape == PhantomShape::YBifurcation) rmax = std::max({p.radius_mm, p.radius2_mm, p.radius3_mm});
  // Open ends stop this far outside the volume, so no end cap or its blur reaches a voxel.
  const double overshoot = 2.0 * (rmax + band) + 2.0;
  // From any inside point, a straight lead of this length ends at least `overshoot` outside.
  const double lead = (hi - lo).norm() + overshoot;

  if (rmax >= std::min(h.x(), h.y()))
    bad("radius", "a tube of radius " + num(rmax) + " mm does not fit the volume's x-y half extent (" +
            num(std::min(h.x(), h.y())) + " mm)");

  PhantomDesign d;
  d.shape = p.shape;
  switch (p.shape) {
    case PhantomShape::STube: {
      const double r = p.radius_mm;
      const double a = degrees_or(p.bend_angle_deg, 60.0);
      const bool automatic = p.bend_radius_mm <= 0.0;
      const double Rb = automatic ? std::min(0.6 * h.z() / std::sin(a), (h.x() - r - band - 1.0) / (1.0 - std::cos(a)))
                                  : p.bend_radius_mm;
      require_bend("bend-radius", Rb, r, automatic);
      const double zc = Rb * std::sin(a);
      const double xc = Rb * (1.0 - std::cos(a));
      if (zc >= h.z()) bad("bend-radius", "the S (" + num(2 * zc) + " mm long) does not fit the volume's z extent");
      const double lead_in = h.z() - zc + overshoot;
      TubeCurve t(Eigen::Vector3d(-xc, 0.0, -zc - lead_in), ez);
      t.append_line(lead_in);
      t.append_arc(Rb, a, ex);
      t.append_arc(Rb, a, -ex);
      t.append_line(lead_in);
      t.set_radius(r, r);
      d.tubes.push_back(t);
      d.bend_radius_mm = Rb;
      d.bend_angle_rad = a;
      d.lead_mm = lead_in;
      break;
    }
    case PhantomShape::Helix: {
      const double r = p.radius_mm;
      const double n = p.helix_turns;
      const double R = p.helix_radius_mm > 0.0 ? p.helix_radius_mm : 0.35 * std::min(h.x(), h.y());
      const double pitch = p.helix_pitch_mm > 0.0 ? p.helix_pitch_mm : 1.2 * h.z() / n;
      const double b = pitch / (2.0 * std::numbers::pi);
      require_bend("helix-radius", (R * R + b * b) / R, r, p.helix_radius_mm <= 0.0);
      if (pitch < 2.0 * (r + band))
        bad("pitch", num(pitch) + " mm leaves the coils closer than their partial-volume band (needs >= " +
                         num(2.0 * (r + band)) + " mm): use a larger --size, fewer --turns or a smaller --radius");
      if (0.5 * n * pitch >= h.z()) bad("pitch", "the coils (" + num(n * pitch) + " mm) do not fit the volume's z extent");
      if (R + r >= std::min(h.x(), h.y())) bad("helix-radius", "the coils do not fit the volume's x-y extent");
      CurvePiece c;
      c.kind = CurvePiece::Kind::Helix;
      c.origin = Eigen::Vector3d(0.0, 0.0, -0.5 * n * pitch);
      c.helix_radius_mm = R;
      c.rise_mm = b;
      c.phase_rad = 0.0;
      c.length_mm = n * 2.0 * std::numbers::pi * std::sqrt(R * R + b * b);
      const CurveFrame f0 = piece_frame(c, 0.0);
      TubeCurve t(f0.position_mm - lead * f0.tangent, f0.tangent);
      t.append_line(lead);
      t.append_piece(c);
      t.append_line(lead);
      t.set_radius(r, r);
      d.tubes.push_back(t);
      d.helix_radius_mm = R;
      d.helix_pitch_mm = pitch;
      d.helix_turns = n;
      d.lead_mm = lead;
      break;
    }
    case PhantomShape::Taper: {
      const double r0 = p.radius_mm, r1 = p.radius2_mm;
      const double k = (r1 - r0) / (2.0 * h.z());
      if (std::abs(k) > 0.2)
        bad("radius2", "the taper changes radius by " + num(std::abs(k)) + " mm per mm; at most 0.2 is accepted");
      const double rs = r0 - k * overshoot, re = r1 + k * overshoot;
      if (std::min(rs, re) < 0.1 * std::min(r0, r1))
        bad("radius2", "the taper's radius extrapolated beyond the volume would vanish");
      TubeCurve t(Eigen::Vector3d(0.0, 0.0, -h.z() - overshoot), ez);
      t.append_line(2.0 * (h.z() + overshoot));
      t.set_radius(rs, re);
      d.tubes.push_back(t);
      break;
    }
    case PhantomShape::YBifurcation: {
      const double a = degrees_or(p.bend_angle_deg, 45.0);
      const bool automatic = p.bend_radius_mm <= 0.0;
      const double Rb = automatic ? 0.5 * h.z() : p.bend_radius_mm;
      require_bend("bend-radius", Rb, std::max(p.radius2_mm, p.radius3_mm), automatic);
      TubeCurve trunk(Eigen::Vector3d(0.0, 0.0, -h.z() - overshoot), ez);
      trunk.append_line(h.z() + overshoot);
      trunk.set_radius(p.radius_mm, p.radius_mm);
      TubeCurve b1(Eigen::Vector3d::Zero(), ez), b2(Eigen::Vector3d::Zero(), ez);
      b1.append_arc(Rb, a, ex);
      b2.append_arc(Rb, a, -ex);
      if (!inside_box(b1.end_position(), lo, hi) || !inside_box(b2.end_position(), lo, hi))
        bad("bend-radius", "the branches' arcs do not fit the volume");
      b1.append_line(lead);
      if (p.blind_end) {
        const double r3 = p.radius3_mm;
        const double u = exit_length(b2.end_position(), b2.end_tangent(), lo, hi) - (2.0 * r3 + band + 1.0);
        if (u < 0.5) bad("blind-end", "branch 2 has no room for a blind end inside the volume");
        b2.append_line(u);
        if (depth_in_box(b2.end_position(), lo, hi) < r3 + band)
          bad("blind-end", "the blind end's cap would touch the volume border");
      } else {
        b2.append_line(lead);
      }
      b1.set_radius(p.radius2_mm, p.radius2_mm);
      b2.set_radius(p.radius3_mm, p.radius3_mm);
      d.tubes = {trunk, b1, b2};
      d.bifurcation = true;
      d.bifurcation_mm = Eigen::Vector3d::Zero();
      d.blind_end = p.blind_end;
      d.bend_radius_mm = Rb;
      d.bend_angle_rad = a;
      break;
    }
  }

  // Every open end must lie far enough outside that neither its cap nor its blur shows.
  auto check_open = [&](const Eigen::Vector3d& end, double r) {
    if (distance_to_box(end, lo, hi) < r + band)
      throw std::logic_error("phantom design: an open end stops too close to the volume");
  };
  for (std::size_t i = 0; i < d.tubes.size(); ++i) {
    const TubeCurve& t = d.tubes[i];
    if (i == 0) check_open(t.position(0.0), t.radius_mm(0.0));
    const bool ends_in_bifurcation = d.bifurcation && i == 0;
    const bool blind = d.blind_end && i + 1 == d.tubes.size();
    if (!ends_in_bifurcation && !blind) check_open(t.end_position(), t.radius_mm(t.length_mm()));
    double s_in = 0.0, s_out = 0.0;
    tube_inside_interval(t, lo, hi, s_in, s_out);
  }
  return d;
}

}  // namespace endoproto
