#include "stages/simulate/duct_run.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "formats/error.hpp"
#include "stages/simulate/agents.hpp"
#include "stages/simulate/dynamics.hpp"

namespace endoproto::sim {

DuctEntry duct_entry(const Centreline& c, const DistanceGrid& grid, double pushed_length_mm,
                     double link_radius_mm, std::string_view where) {
  const int src = c.source_node();
  if (src < 0) fail(where, "nodes", "the centreline has no source node");
  DuctEntry e;
  // A centreline ends on the duct's openings, where the lumen meets the grid's border or a cap:
  // its end points lie on the wall within the interpolation's error, a fraction of a voxel.
  const auto& h = grid.geometry.spacing_mm;
  const double tolerance_mm = 0.25 * std::min({h[0], h[1], h[2]});
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const CentrelineBranch& br = c.branches[b];
    for (std::size_t i = 0; i < br.points.size(); ++i) {
      const CentrelinePoint& p = br.points[i];
      const double phi = grid.distance(p.position_mm);
      if (!(phi < tolerance_mm))
        fail(where, "branches[" + std::to_string(b) + "].points[" + std::to_string(i) + "]",
             "lies outside the grid's lumen (signed distance " + std::to_string(phi) + " mm)");
      e.longest_path_mm = std::max(e.longest_path_mm, p.arc_mm);
    }
  }
  const std::optional<CentrelineEntry> ce = centreline_entry(c);
  if (!ce) fail(where, "branches", "no branch leaves the source with a defined tangent");
  const int entry_branch = ce->branch;
  e.source_mm = ce->source_mm;
  e.tangent = ce->axis;
  e.start_span_mm = ce->span_mm;
  e.introducer_depth_mm =
      introducer_depth_mm(c.branches[static_cast<std::size_t>(entry_branch)], grid, e, link_radius_mm);
  if (e.introducer_depth_mm < 0.0)
    fail(where, "branches[" + std::to_string(entry_branch) + "]",
         "the duct never clears the chain's radius plus " + std::to_string(kEntryClearanceMarginMm) +
             " mm along the branch leaving the source: narrower than the chain at its entry");
  if (pushed_length_mm > e.longest_path_mm)
    fail(where, "links", "the run pushes " + std::to_string(pushed_length_mm) +
                             " mm of chain past the entry, longer than the longest path of the duct from its source (" +
                             std::to_string(e.longest_path_mm) +
                             " mm): more links than the duct can hold (or a shorter --depth or --duration)");
  return e;
}

double introducer_depth_mm(const CentrelineBranch& branch, const DistanceGrid& grid, const DuctEntry& entry,
                           double link_radius_mm) {
  const double clearance_mm = link_radius_mm + kEntryClearanceMarginMm;
  for (const CentrelinePoint& p : branch.points)
    if (grid.distance(p.position_mm) <= -clearance_mm)
      return std::max(0.0, (p.position_mm - entry.source_mm).dot(entry.tangent));
  return -1.0;
}

void place_at_entry(SimulationModel& model, const DuctEntry& entry) {
  const Vec3 z = entry.tangent;
  // Any unit x normal to the tangent: the chain is axisymmetric apart from its joint axes.
  Vec3 helper = std::abs(z.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 x = (helper - helper.dot(z) * z).normalized();
  const Vec3 y = z.cross(x);
  model.chain.base_rotation.col(0) = x;
  model.chain.base_rotation.col(1) = y;
  model.chain.base_rotation.col(2) = z;
  double length_m = 0.0;
  for (double l : model.chain.length_m) length_m += l;
  model.chain.base_position_m = entry.source_mm * 1e-3 - length_m * z;
  model.contact.entry_point_m = (entry.source_mm + entry.introducer_depth_mm * entry.tangent) * 1e-3;
  model.contact.entry_direction = z;
  model.contact.introducer_radius_m = model.chain.link_radius_m + kIntroducerClearanceMm * 1e-3;
}

static double distance_to_centreline_mm(const Centreline& c, const Vec3& p_mm) {
  double best = std::numeric_limits<double>::infinity();
  for (const CentrelineBranch& br : c.branches)
    for (std::size_t i = 0; i + 1 < br.points.size(); ++i) {
      const Vec3 a = br.points[i].position_mm, b = br.points[i + 1].position_mm;
      const Vec3 ab = b - a;
      const double L2 = ab.squaredNorm();
      const double t = L2 > 0 ? std::clamp((p_mm - a).dot(ab) / L2, 0.0, 1.0) : 0.0;
      best = std::min(best, (a + t * ab - p_mm).norm());
    }
  return best;
}

DuctRunResult run_in_duct(const SimulationModel& model, const Centreline& centreline,
                          const DuctEntry& entry, const DuctRunOptions& o) {
  Simulation sim(model, o.sim);
  sim.set_passive();
  const int N = model.chain.n_links;
  const bool follow = o.controller == ControllerType::Follow;
  const bool agents = o.controller == ControllerType::Agents;
  AgentsController agents_controller(sim.model());
  std::vector<char> engaged(static_cast<size_t>(N + 1), 0);
  DuctPath path;
  Eigen::VectorXd orders = Eigen::VectorXd::Zero(N + 1);
  if (follow) {
    path = o.target_mm ? path_to_point(centreline, *o.target_mm, &entry.tangent)
                       : farthest_path(centreline, &entry.tangent);
    blend_path_start(path, entry.tangent, entry.start_span_mm);
  }
  const long control_every = std::max(1L, std::lround(o.control_period_s / o.sim.dt_s));
  DuctRunResult r;
  r.trajectory.links = N;
  std::vector<double> angles(static_cast<size_t>(N)), forces(static_cast<size_t>(N));
  const double dt = o.sim.dt_s;
  const long total = std::lround(o.duration_s / dt);
  const long every = std::max(1L, std::lround(o.sample_period_s / dt));
  auto sample = [&] {
    for (int j = 1; j <= N; ++j) {
      angles[static_cast<size_t>(j - 1)] = sim.q()[j] * 180.0 / std::numbers::pi;
      forces[static_cast<size_t>(j - 1)] = sim.contact().body_normal_force_N[static_cast<size_t>(j)];
    }
    r.trajectory.append(sim.time_s(), sim.q()[0] * 1e3, angles.data(), forces.data());
    if (o.sim.wall) {
      const MovingWall::State w = o.sim.wall->at(sim.time_s());
      r.trajectory.append_wall(w.offset_mm.data(), w.scale);
      r.max_wall_displacement_mm = std::max(r.max_wall_displacement_mm, o.sim.wall->displacement_mm(w));
      r.max_wall_speed_mm_s = std::max(r.max_wall_speed_mm_s, o.sim.wall->speed_mm_s(w));
    }
    const ChainData& d = sim.data();
    for (int b = 1; b <= N; ++b) {
      const Vec3 p_mm = d.world_p[b] * 1e3;
      if ((p_mm - entry.source_mm).dot(entry.tangent) <= 0.0) continue;  // still outside
      r.max_centreline_deviation_mm =
          std::max(r.max_centreline_deviation_mm, distance_to_centreline_mm(centreline, p_mm));
    }
  };
  // With a target, how far the head's tip is from the target's ball, mm, at the current state
  // (the simulation's kinematics are those of the last step's start).
  ChainData tip(sim.model().chain);
  auto tip_gap_mm = [&] {
    forward_kinematics(sim.model().chain, tip, sim.q(), sim.qd());
    const Vec3 tip_mm = (tip.world_p[N] + tip.world_R[N].col(2) * sim.model().chain.length_m[N]) * 1e3;
    return (tip_mm - *o.target_mm).norm() - o.target_radius_mm;
  };
  // k counts steps of dt: the controllers act every control_every of them and the samples are
  // taken every `every`; a quiet step (SimulationOptions::quiet_step_s) never crosses either.
  const bool controlled = follow || agents;
  for (long k = 0; k < total;) {
    if (follow && k % control_every == 0) {
      follow_orders(sim.model(), path, sim.q()[0], orders);
      sim.set_joint_orders(orders);
    }
    if (agents && k % control_every == 0) {
      // The sensors read the contact of the last step (none before the first one).
      agents_controller.update(sim.contact().body_normal_force_local_N, sim.q(),
                               static_cast<double>(control_every) * dt, orders, engaged);
      // A joint still in the introducer is not driven: the tube holds it straight, and heating
      // its springs would only spend energy (and release it as a kick when the joint comes out).
      const ChainData& d = sim.data();
      const ContactParams& cp = sim.model().contact;
      for (int b = 1; b <= N; ++b)
        if (past_entry_m(cp, d.world_p[b]) < 0.0) engaged[static_cast<size_t>(b)] = 0;
      sim.set_joint_orders(orders, engaged);
    }
    long next = std::min(total, (k / every + 1) * every);
    if (controlled) next = std::min(next, (k / control_every + 1) * control_every);
    if (o.target_mm && tip_gap_mm() < kTargetApproachMm) next = k + 1;
    if (o.depth_mm) {
      // The run stops within a step of dt past the depth, as with fixed steps.
      const double per_step_mm = std::abs(sim.qd()[0]) * 1e3 * dt;
      const double left_mm = *o.depth_mm - sim.q()[0] * 1e3;
      if (per_step_mm > 0.0 && left_mm < static_cast<double>(next - k) * per_step_mm)
        next = k + std::max(1L, static_cast<long>(std::floor(left_mm / per_step_mm)));
    }
    const long m = sim.advance(next - k);
    k += m;
    const ContactSummary& c = sim.contact();
    r.max_contact_force_N = std::max(r.max_contact_force_N, c.total_normal_force_N);
    r.contact_impulse_Ns += c.total_normal_force_N * dt * static_cast<double>(m);
    r.max_penetration_mm = std::max(r.max_penetration_mm, c.max_penetration_m * 1e3);
    r.max_self_overlap_mm = std::max(r.max_self_overlap_mm, sim.self_contact().max_overlap_m * 1e3);
    if (k == 1 || k % every == 0) sample();
    if (o.target_mm) {
      const double gap = tip_gap_mm();
      r.closest_approach_mm = std::min(r.closest_approach_mm, gap + o.target_radius_mm);
      if (gap <= 0.0) {
        r.reached_target = true;
        r.time_to_target_s = sim.time_s();
        break;
      }
    }
    if (o.depth_mm && sim.q()[0] * 1e3 >= *o.depth_mm) {
      r.reached_target = true;
      r.time_to_target_s = sim.time_s();
      break;
    }
  }
  if (r.trajectory.time_s.back() != sim.time_s()) sample();
  r.simulated_time_s = sim.time_s();
  r.steps = sim.steps();
  r.reached_depth_mm = sim.q()[0] * 1e3;
  r.mean_contact_force_N = r.simulated_time_s > 0 ? r.contact_impulse_Ns / r.simulated_time_s : 0.0;
  r.sma_energy_J = sim.sma_energy_J();
  r.stalled = sim.stalled();
  r.stall_time_s = sim.stall_time_s();
  return r;
}

}  // namespace endoproto::sim
