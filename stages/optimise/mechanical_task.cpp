#include "stages/optimise/mechanical_task.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "formats/error.hpp"
#include "stages/simulate/model_from_design.hpp"
#include "stages/simulate/simulator.hpp"
#include "stages/simulate/trajectory_geometry.hpp"

namespace endoproto {

namespace {

Centreline one_branch(const Trajectory& t) {
  Centreline c;
  CentrelineBranch b;
  for (const Eigen::Vector3d& p : t.points_mm) {
    CentrelinePoint cp;
    cp.position_mm = p;
    b.points.push_back(cp);
  }
  c.branches.push_back(std::move(b));
  build_nodes(c);
  return c;
}

// Arc length (mm) of the point of the polyline nearest to p.
double projected_arc_mm(const Trajectory& t, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity(), arc = 0.0;
  for (int i = 0; i + 1 < t.size(); ++i) {
    const Eigen::Vector3d a = t.points_mm[static_cast<std::size_t>(i)];
    const Eigen::Vector3d ab = t.points_mm[static_cast<std::size_t>(i) + 1] - a;
    const double L2 = ab.squaredNorm();
    const double s = L2 > 0.0 ? std::clamp((p - a).dot(ab) / L2, 0.0, 1.0) : 0.0;
    const double d = (a + s * ab - p).squaredNorm();
    if (d < best) {
      best = d;
      arc = t.arc_mm[static_cast<std::size_t>(i)] + s * std::sqrt(L2);
    }
  }
  return arc;
}

}  // namespace

MechanicalTask::MechanicalTask(Trajectory trajectory, const DistanceGrid* grid, std::string_view grid_where)
    : trajectory_(std::move(trajectory)), grid_(grid) {
  path_ = one_branch(trajectory_);
  const CentrelineBranch& b = path_.branches.front();
  entry_.source_mm = b.points.front().position_mm;
  // The centreline's own entry axis (fitted with its radii) when the trajectory carries it.
  const bool axis = trajectory_.entry_axis.norm() > 0.5;
  entry_.tangent = axis ? Eigen::Vector3d(trajectory_.entry_axis.normalized()) : branch_start_axis(b);
  entry_.start_span_mm = axis ? trajectory_.entry_span_mm : branch_start_span_mm(b);
  entry_.longest_path_mm = b.points.back().arc_mm;
  // The simulator's own check (duct_entry) also refuses a chain longer than the duct's longest
  // path; here the run stops at the target, so only the path to the target must be in the lumen.
  if (grid_) {
    for (int i = 0; i <= trajectory_.target_index; ++i) {
      const double phi = grid_->distance(trajectory_.points_mm[static_cast<std::size_t>(i)]);
      if (!(phi < 0.0)) {
        std::ostringstream s;
        s << "trajectory point " << i << " (" << trajectory_.where << ") lies outside the grid's lumen (signed distance "
          << phi << " mm): the grid and the centreline do not describe the same duct";
        fail(grid_where, "distance_mm", s.str());
      }
    }
  }
  distance_ = std::make_shared<const PolylineDistance>(trajectory_.points_mm);
}

void MechanicalTask::set_motion(DuctMotion motion, const Centreline& duct, double link_radius_mm, double duration_s) {
  if (!grid_) throw std::invalid_argument("duct_motion: a moving duct needs the duct's grid (level 3)");
  motion_ = std::make_shared<const DuctMotion>(std::move(motion));
  auto wall = std::make_shared<sim::MovingWall>(*motion_, *grid_, duct);
  sim::DuctEntry entry = entry_;
  entry.introducer_depth_mm =
      std::max(0.0, sim::introducer_depth_mm(path_.branches.front(), *grid_, entry_, link_radius_mm));
  // The contact's entry point, as place_at_entry sets it and endoproto-simulate checks it.
  const Eigen::Vector3d entry_mm = entry.source_mm + entry.introducer_depth_mm * entry.tangent;
  wall->set_entry(entry_mm, entry.tangent);
  sim::check_entry_stays_in_lumen(*wall, entry_mm, duration_s);
  wall_ = std::move(wall);
  wall_link_radius_mm_ = link_radius_mm;
}

DuctRunMeasures MechanicalTask::run(const ChainDesign& design, bool contact, const DuctRunSettings& s) const {
  sim::SimulationModel model = sim::model_from_design(design, "design");
  const bool with_grid = contact && grid_ != nullptr;
  // The introducer reaches as far into the duct as endoproto-simulate's does for this chain (a
  // chain that never clears the entry starts in contact, and the cost says so).
  sim::DuctEntry entry = entry_;
  if (with_grid)
    entry.introducer_depth_mm =
        std::max(0.0, sim::introducer_depth_mm(path_.branches.front(), *grid_, entry_, 0.5 * design.links.diameter_mm));
  sim::place_at_entry(model, entry);
  const bool moving = with_grid && wall_ != nullptr;
  if (moving && 0.5 * design.links.diameter_mm != wall_link_radius_mm_)
    throw std::logic_error("duct_motion: the wall's entry was set for another link diameter");
  DuctRunMeasures m;
  m.dt_s = s.dt_s > 0.0 ? std::min(s.dt_s, sim::stable_time_step(model, false, s.integrator))
                        : sim::stable_time_step(model, with_grid, s.integrator);
  m.depth_mm = target_arc_mm();
  const double speed = design.base.insertion_speed_mm_per_s;
  m.duration_s = m.depth_mm / speed + s.settle_s;

  sim::DuctRunOptions o;
  o.sim.grid = with_grid ? grid_ : nullptr;
  o.sim.wall = moving ? wall_.get() : nullptr;
  o.sim.integrator = s.integrator;
  o.sim.dt_s = m.dt_s;
  // As endoproto-simulate's duct runs, so that a design replays there with the same figures.
  o.sim.quiet_step_s = s.integrator == sim::Integrator::Implicit ? sim::quiet_time_step(model) : 0.0;
  o.sim.base = sim::BaseDrive::Speed;
  o.sim.insertion_speed_m_s = speed * 1e-3;
  o.sim.max_insertion_force_N = design.base.max_insertion_force_N;
  o.duration_s = m.duration_s;
  o.depth_mm = m.depth_mm;
  o.sample_period_s = s.sample_period_s;
  o.controller = design.controller.type;
  m.run = sim::run_in_duct(model, path_, entry, o);

  // Tracking and reach from the recorded joint angles through the same model's kinematics.
  const ChainTrajectory& t = m.run.trajectory;
  const int N = t.links;
  const std::vector<Eigen::Vector3d> pts = sim::trajectory_joint_points_mm(model, t);
  double sum = 0.0, sum2 = 0.0, worst = 0.0;
  long count = 0;
  const auto inside = [&](const Eigen::Vector3d& p) { return (p - entry_.source_mm).dot(entry_.tangent) > 0.0; };
  const auto add = [&](const Eigen::Vector3d& p) {
    if (!inside(p)) return;
    const double d = distance_->distance(p);
    sum += d;
    sum2 += d * d;
    worst = std::max(worst, d);
    ++count;
  };
  const std::size_t per = static_cast<std::size_t>(N + 1);
  for (std::size_t k = 0; k < t.samples(); ++k) {
    const Eigen::Vector3d* p = &pts[k * per];
    for (std::size_t j = 0; j < per; ++j) {
      add(p[j]);
      if (j + 1 < per) add(0.5 * (p[j] + p[j + 1]));
    }
  }
  if (count > 0) {
    m.mean_distance_mm = sum / double(count);
    m.rms_distance_mm = std::sqrt(sum2 / double(count));
  }
  m.max_distance_mm = worst;
  const Eigen::Vector3d tip = pts.back();
  const double arc = inside(tip) ? projected_arc_mm(trajectory_, tip) : 0.0;
  m.reach_fraction = std::min(1.0, arc / target_arc_mm());
  int reached = 0;
  while (reached < trajectory_.target_index &&
         trajectory_.arc_mm[static_cast<std::size_t>(reached) + 1] <= arc)
    ++reached;
  m.reached_index = reached;
  return m;
}

}  // namespace endoproto
