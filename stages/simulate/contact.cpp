#include "stages/simulate/contact.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace endoproto::sim {

std::vector<InteractionPoint> make_interaction_points(const ChainModel& model, int rings,
                                                      int per_ring) {
  std::vector<InteractionPoint> points;
  const double r = model.link_radius_m;
  auto ring = [&](int body, double z, double phase) {
    for (int k = 0; k < per_ring; ++k) {
      const double a = 2.0 * std::numbers::pi * (k + phase) / per_ring;
      points.push_back({body, Vec3(r * std::cos(a), r * std::sin(a), z)});
    }
  };
  for (int b = 1; b <= model.n_links; ++b)
    for (int j = 0; j < rings; ++j) ring(b, model.length_m[b] * (j + 0.5) / rings, 0.5 * (j % 2));
  if (model.n_links > 0) {
    const int head = model.n_links;
    ring(head, model.length_m[head], 0.0);
    points.push_back({head, Vec3(0, 0, model.length_m[head])});
  }
  return points;
}

namespace {

// Offset of world point p from the entry axis, normal to it (m).
Vec3 radial_offset(const Vec3& p, const ContactParams& params) {
  const Vec3 e = p - params.entry_point_m;
  return e - e.dot(params.entry_direction) * params.entry_direction;
}

// Returns a lower bound (m) of how far the point may move before it touches a wall: in the
// introducer, the bore's play or the way to the entry plane; in the duct, half the grid's
// distance at the point (the interpolant's slope can exceed 1 near the wall); 0 in contact.
double add_point_force(const ChainModel&, ChainData& data, const DistanceGrid& grid,
                       const InteractionPoint& ip, const ContactParams& params, ContactSummary& s,
                       const WallAtTime* wall) {
  const Mat3& R = data.world_R[ip.body];
  const Vec3 p_world = data.world_p[ip.body] + R * ip.local_m;
  const double past = past_entry_m(params, p_world);
  const bool introducer = past < 0.0;
  Vec3 n_out;  // out of the lumen (or the bore), into the wall
  double delta;
  Vec3 wall_velocity_m_s = Vec3::Zero();  // world; the introducer stands still
  if (introducer) {
    const Vec3 r = radial_offset(p_world, params);
    const double rn = r.norm();
    // Past the plane, the duct's wall takes over.
    if (!(rn > params.introducer_radius_m)) return std::min(params.introducer_radius_m - rn, -past);
    n_out = r / rn;
    delta = rn - params.introducer_radius_m;
  } else if (wall) {
    const MovingWall::Located at = wall->wall->locate(wall->state, p_world * 1000.0);
    if (params.broad_phase && params.interpolation == GridInterpolation::CatmullRom) {
      ++s.grid_samples;
      const double d = wall->wall->broad_distance_at_mm(at) + params.broad_phase_margin_mm;
      if (d < 0.0) return -1e-3 * d;
    }
    ++s.grid_samples;
    const MovingWall::Sample g = wall->wall->sample_at(wall->state, at, params.interpolation);
    if (!(g.distance_mm > 0.0)) return -0.5e-3 * g.distance_mm;
    const double norm = g.gradient.norm();
    if (!(norm > 1e-12)) return 0.0;
    n_out = g.gradient / norm;
    delta = g.distance_mm * 1e-3;
    wall_velocity_m_s = g.wall_velocity_mm_s * 1e-3;
  } else {
    // With the broad phase, a point's own trilinear sample, a few times cheaper than the
    // Catmull-Rom one, proves it clear by the same margin as a ring's (most points of a ring
    // that meets the narrow phase face away from the wall).
    if (params.broad_phase && params.interpolation == GridInterpolation::CatmullRom) {
      ++s.grid_samples;
      const double d = grid.distance(p_world * 1000.0, GridInterpolation::Trilinear) + params.broad_phase_margin_mm;
      if (d < 0.0) return -1e-3 * d;
    }
    ++s.grid_samples;
    const DistanceSample g = grid.sample(p_world * 1000.0, params.interpolation);
    if (!(g.distance_mm > 0.0)) return -0.5e-3 * g.distance_mm;
    const double norm = g.gradient.norm();
    if (!(norm > 1e-12)) return 0.0;
    n_out = g.gradient / norm;
    delta = g.distance_mm * 1e-3;
  }

  const Vec6& v = data.v[ip.body];  // body frame, at the body origin
  const Vec3 v_local = v.tail<3>() + v.head<3>().cross(ip.local_m);
  Vec3 v_world = R * v_local;
  if (wall) v_world -= wall_velocity_m_s;  // relative to the wall
  const double delta_dot = n_out.dot(v_world);

  double fn = 0.0, dfn_ddelta = 0.0, dfn_ddelta_dot = 0.0;
  if (params.law == ContactLaw::KelvinVoigt) {
    fn = params.stiffness_N_m * delta + params.damping_Ns_m * delta_dot;
    dfn_ddelta = params.stiffness_N_m;
    dfn_ddelta_dot = params.damping_Ns_m;
  } else {
    const double p = params.hunt_crossley_exponent, a = 1.5 * params.hunt_crossley_alpha_s_m;
    const double kdp = params.stiffness_N_m * std::pow(delta, p);
    fn = kdp * (1.0 + a * delta_dot);
    dfn_ddelta = p * kdp / delta * (1.0 + a * delta_dot);
    dfn_ddelta_dot = kdp * a;
  }
  if (!(fn > 0.0)) return 0.0;  // the wall never pulls
  Vec3 F = -fn * n_out;
  const Vec3 vt = v_world - delta_dot * n_out;
  const double eps = params.friction_regularisation_m_s;
  const double speed_t = std::sqrt(vt.squaredNorm() + eps * eps);
  if (params.friction_coefficient > 0.0) F -= params.friction_coefficient * fn * vt / speed_t;
  const Vec3 F_local = R.transpose() * F;
  data.f_ext[ip.body].head<3>() += ip.local_m.cross(F_local);
  data.f_ext[ip.body].tail<3>() += F_local;
  if (data.linearise_ext) {
    // Normal: dF = -(dfn/ddelta n n^T) dx - (dfn/ddelta_dot n n^T) dv. Friction at a fixed normal
    // force: dF_t = -mu fn (P / s - v_t v_t^T / s^3) dv with P = 1 - n n^T, s = sqrt(|v_t|^2 +
    // eps^2), positive semi-definite (its smallest eigenvalue is mu fn eps^2 / s^3 along v_t).
    const Vec3 n_local = R.transpose() * n_out;
    data.ext_linearised[ip.body] = 1;
    add_rank_one_point_matrix(data.K_ext[ip.body], ip.local_m, n_local, std::max(0.0, dfn_ddelta));
    add_rank_one_point_matrix(data.D_ext[ip.body], ip.local_m, n_local, std::max(0.0, dfn_ddelta_dot));
    if (params.friction_coefficient > 0.0) {
      const Vec3 vt_local = R.transpose() * vt;
      const double mu_fn = params.friction_coefficient * fn;
      const Mat3 A = mu_fn * ((Mat3::Identity() - n_local * n_local.transpose()) / speed_t -
                              vt_local * vt_local.transpose() / (speed_t * speed_t * speed_t));
      data.D_ext[ip.body] += point_matrix_to_body(ip.local_m, A);
    }
  }

  if (introducer) {
    s.introducer_normal_force_N += fn;
    if (delta > s.introducer_max_penetration_m) {
      s.introducer_max_penetration_m = delta;
      s.introducer_max_penetration_body = ip.body;
    }
    return 0.0;
  }
  ++s.active_points;
  s.total_normal_force_N += fn;
  s.max_normal_force_N = std::max(s.max_normal_force_N, fn);
  s.body_normal_force_N[ip.body] += fn;
  s.body_normal_force_local_N[ip.body] += fn * (R.transpose() * n_out);
  if (delta > s.max_penetration_m) {
    s.max_penetration_m = delta;
    s.max_penetration_body = ip.body;
  }
  return 0.0;
}

}  // namespace

void accumulate_contact_forces(const ChainModel& model, ChainData& data, const DistanceGrid& grid,
                               const std::vector<InteractionPoint>& points,
                               const ContactParams& params, ContactSummary& s, ContactCache* cache,
                               const WallAtTime* wall) {
  s.total_normal_force_N = 0.0;
  s.max_normal_force_N = 0.0;
  s.max_penetration_m = 0.0;
  s.max_penetration_body = -1;
  s.active_points = 0;
  s.grid_samples = 0;
  s.introducer_normal_force_N = 0.0;
  s.introducer_max_penetration_m = 0.0;
  s.introducer_max_penetration_body = -1;
  s.clearance_m = std::numeric_limits<double>::infinity();
  s.body_normal_force_N.assign(static_cast<size_t>(model.dofs()), 0.0);
  s.body_normal_force_local_N.assign(static_cast<size_t>(model.dofs()), Vec3::Zero());
  const double margin_m = params.broad_phase_margin_mm * 1e-3;
  // Cache slots: a ring by the index of its first point, a link after all points by its body.
  if (cache && cache->slack_m.size() != points.size() + static_cast<std::size_t>(model.dofs())) {
    cache->slack_m.assign(points.size() + static_cast<std::size_t>(model.dofs()), 0.0);
    cache->centre_m.assign(cache->slack_m.size(), Vec3::Zero());
  }
  // Where a body part (a segment a-b of the chain's axis, or a point a = b, dilated by rho)
  // reaches behind the entry plane, it is clear of the introducer's bore when both ends are:
  // the distance from the axis is convex along a segment. Each proof lowers the clearance to
  // its slack: to touch the bore, a part must both be behind the plane and cross the bore's
  // play, so the larger of the two ways is a bound.
  const double bore = params.introducer_radius_m;
  double clearance = std::numeric_limits<double>::infinity();
  auto bore_clear = [&](const Vec3& a, const Vec3& b, double rho) {
    const double past = std::min(past_entry_m(params, a), past_entry_m(params, b)) - rho;
    const double play = bore - rho - std::max(radial_offset(a, params).norm(), radial_offset(b, params).norm());
    const double bound = std::max(past, play);
    if (past < 0.0 && !(play > 0.0)) return false;
    if (bound > 0.0) clearance = std::min(clearance, bound);
    return true;
  };
  // True when the sphere (centre c, radius rho, metres) is wholly behind the entry plane, or
  // proved inside the lumen by one sample or by the cache (slot k).
  // A sphere just behind the plane (within kNearPlaneM) is also proved against the grid, for the
  // clearance: the plane alone would give it none as it crosses.
  constexpr double kNearPlaneM = 1e-3;
  auto grid_clear = [&](const Vec3& c, double rho, std::size_t k) {
    const double behind = -past_entry_m(params, c) - rho;
    if (behind > kNearPlaneM) {
      clearance = std::min(clearance, behind);
      return true;
    }
    // A proof worn to half its slack is renewed, so that the clearance stays of the order of
    // the part's real distance to the wall.
    // In a moving duct, the centre in the displaced duct's frame, where the bound stands still.
    const Vec3 cw = wall ? Vec3(c - wall->state.offset_mm * 1e-3) : c;
    double slack = -1.0;
    if (cache && cache->slack_m[k] > 0.0) slack = cache->slack_m[k] - (cw - cache->centre_m[k]).norm();
    if (!(slack > 0.5 * (cache ? cache->slack_m[k] : 0.0))) {
      ++s.grid_samples;
      const double d_mm = wall ? wall->wall->broad_distance_mm(wall->state, c * 1000.0)
                               : grid.distance(c * 1000.0, GridInterpolation::Trilinear);
      slack = -(d_mm * 1e-3 + rho + margin_m);
      if (cache) {
        cache->slack_m[k] = slack;
        cache->centre_m[k] = cw;
      }
    }
    const double bound = std::max(behind, slack);
    if (bound > 0.0) clearance = std::min(clearance, bound);
    return bound > 0.0;
  };
  const std::size_t n = points.size();
  int link_body = -1;
  for (std::size_t i = 0; i < n;) {
    const InteractionPoint& first = points[i];
    const int body = first.body;
    const Mat3& R = data.world_R[body];
    if (params.broad_phase) {
      if (body != link_body) {
        link_body = body;
        const double L = model.length_m[body], r = model.link_radius_m;
        const Vec3& a = data.world_p[body];
        if (bore_clear(a, a + R.col(2) * L, r) &&
            grid_clear(a + R.col(2) * (0.5 * L), 0.5 * L + r, n + static_cast<std::size_t>(body))) {
          while (i < n && points[i].body == body) ++i;
          continue;
        }
      }
      std::size_t end = i;
      double rho2 = 0.0;
      while (end < n && points[end].body == body && points[end].local_m.z() == first.local_m.z()) {
        rho2 = std::max(rho2, points[end].local_m.head<2>().squaredNorm());
        ++end;
      }
      const double rho = std::sqrt(rho2);
      const Vec3 c = data.world_p[body] + R.col(2) * first.local_m.z();
      if (end - i > 1 && bore_clear(c, c, rho) && grid_clear(c, rho, i)) {
        i = end;
        continue;
      }
      for (; i < end; ++i)
        clearance = std::min(clearance, add_point_force(model, data, grid, points[i], params, s, wall));
    } else {
      clearance = std::min(clearance, add_point_force(model, data, grid, first, params, s, wall));
      ++i;
    }
  }
  s.clearance_m = clearance;
}

}  // namespace endoproto::sim
