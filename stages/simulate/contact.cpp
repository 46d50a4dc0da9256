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

void add_point_force(const ChainModel&, ChainData& data, const DistanceGrid& grid,
                     const InteractionPoint& ip, const ContactParams& params, ContactSummary& s) {
  const Mat3& R = data.world_R[ip.body];
  const Vec3 p_world = data.world_p[ip.body] + R * ip.local_m;
  if ((p_world - params.entry_point_m).dot(params.entry_direction) < 0.0) return;
  ++s.grid_samples;
  const DistanceSample g = grid.sample(p_world * 1000.0, params.interpolation);
  if (!(g.distance_mm > 0.0)) return;
  const double norm = g.gradient.norm();
  if (!(norm > 1e-12)) return;
  const Vec3 n_out = g.gradient / norm;  // out of the lumen, into the tissue
  const double delta = g.distance_mm * 1e-3;

  const Vec6& v = data.v[ip.body];  // body frame, at the body origin
  const Vec3 v_local = v.tail<3>() + v.head<3>().cross(ip.local_m);
  const Vec3 v_world = R * v_local;
  const double delta_dot = n_out.dot(v_world);

  double fn = 0.0;
  if (params.law == ContactLaw::KelvinVoigt) {
    fn = params.stiffness_N_m * delta + params.damping_Ns_m * delta_dot;
  } else {
    fn = params.stiffness_N_m * std::pow(delta, params.hunt_crossley_exponent) *
         (1.0 + 1.5 * params.hunt_crossley_alpha_s_m * delta_dot);
  }
  if (!(fn > 0.0)) return;  // the wall never pulls
  Vec3 F = -fn * n_out;
  if (params.friction_coefficient > 0.0) {
    const Vec3 vt = v_world - delta_dot * n_out;
    const double eps = params.friction_regularisation_m_s;
    F -= params.friction_coefficient * fn * vt / std::sqrt(vt.squaredNorm() + eps * eps);
  }
  const Vec3 F_local = R.transpose() * F;
  data.f_ext[ip.body].head<3>() += ip.local_m.cross(F_local);
  data.f_ext[ip.body].tail<3>() += F_local;

  ++s.active_points;
  s.total_normal_force_N += fn;
  s.max_normal_force_N = std::max(s.max_normal_force_N, fn);
  s.body_normal_force_N[ip.body] += fn;
  s.body_normal_force_local_N[ip.body] += fn * (R.transpose() * n_out);
  if (delta > s.max_penetration_m) {
    s.max_penetration_m = delta;
    s.max_penetration_body = ip.body;
  }
}

}  // namespace

void accumulate_contact_forces(const ChainModel& model, ChainData& data, const DistanceGrid& grid,
                               const std::vector<InteractionPoint>& points,
                               const ContactParams& params, ContactSummary& s) {
  s.total_normal_force_N = 0.0;
  s.max_normal_force_N = 0.0;
  s.max_penetration_m = 0.0;
  s.max_penetration_body = -1;
  s.active_points = 0;
  s.grid_samples = 0;
  s.body_normal_force_N.assign(static_cast<size_t>(model.dofs()), 0.0);
  s.body_normal_force_local_N.assign(static_cast<size_t>(model.dofs()), Vec3::Zero());
  const double margin_m = params.broad_phase_margin_mm * 1e-3;
  // True when the sphere (centre c, radius rho, metres) is wholly behind the entry plane or
  // proved inside the lumen by one sample.
  auto clear = [&](const Vec3& c, double rho) {
    if ((c - params.entry_point_m).dot(params.entry_direction) < -rho) return true;
    ++s.grid_samples;
    return grid.distance(c * 1000.0, GridInterpolation::Trilinear) * 1e-3 < -(rho + margin_m);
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
        const double half = 0.5 * model.length_m[body];
        if (clear(data.world_p[body] + R.col(2) * half, half + model.link_radius_m)) {
          while (i < n && points[i].body == body) ++i;
          continue;
        }
      }
      std::size_t end = i;
      double rho = 0.0;
      while (end < n && points[end].body == body && points[end].local_m.z() == first.local_m.z()) {
        rho = std::max(rho, points[end].local_m.head<2>().norm());
        ++end;
      }
      if (end - i > 1 &&
          clear(data.world_p[body] + R.col(2) * first.local_m.z(), rho)) {
        i = end;
        continue;
      }
      for (; i < end; ++i) add_point_force(model, data, grid, points[i], params, s);
    } else {
      add_point_force(model, data, grid, first, params, s);
      ++i;
    }
  }
}

}  // namespace endoproto::sim
