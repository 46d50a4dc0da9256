#include "stages/simulate/live_session.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "formats/error.hpp"
#include "stages/simulate/agents.hpp"
#include "stages/simulate/dynamics.hpp"
#include "stages/simulate/follow.hpp"
#include "stages/simulate/moving_wall.hpp"

namespace endoproto::nav {

using sim::Vec3;

namespace {

// Manual: the head's tip is recorded every this much insertion (mm).
constexpr double kManualPathStepMm = 0.5;

// The last joint about each axis: the head's bending joints (x first, then y; 0 when none).
std::pair<int, int> head_joints(const sim::ChainModel& chain) {
  int jx = 0, jy = 0;
  for (int j = chain.n_links; j >= 1 && (jx == 0 || jy == 0); --j) {
    if (chain.axis[static_cast<std::size_t>(j)] == sim::JointAxis::X && jx == 0) jx = j;
    if (chain.axis[static_cast<std::size_t>(j)] == sim::JointAxis::Y && jy == 0) jy = j;
  }
  return {jx, jy};
}

}  // namespace

struct Session::Impl {
  SessionInputs inputs;
  SessionOptions options;
  sim::SimulationModel model;
  sim::DuctEntry entry;
  std::optional<sim::MovingWall> wall;
  sim::SimulationOptions sim_options;
  std::optional<sim::Simulation> simulation;
  std::optional<sim::AgentsController> agents;
  sim::DuctPath follow_path, manual_path;
  double max_insertion_mm = 0.0;
  long control_every = 1, sample_every = 1;
  int head_x = 0, head_y = 0;

  // Command state (reset by Reset).
  NavController controller = NavController::Passive;
  bool paused = false;
  bool control_now = false;
  double push_mm_s = 0.0;        // the user's speed
  double drive_mm_s = 0.0;       // the speed given to the simulation (0 at a bound)
  bool held_at_bound = false;
  double bend_x = 0.0, bend_y = 0.0;
  Eigen::VectorXd orders;
  std::vector<char> engaged;
  std::uint64_t last_seq = 0;
  std::string error;
  ChainTrajectory trajectory;
  std::vector<LoggedCommand> log;
  SessionObserver* observer = nullptr;
  mutable std::optional<sim::ChainData> kinematics;
  std::vector<double> angles, forces;

  void start() {
    simulation.emplace(model, sim_options);
    simulation->set_passive();
    agents->reset();
    const int N = model.chain.n_links;
    orders = Eigen::VectorXd::Zero(N + 1);
    engaged.assign(static_cast<std::size_t>(N + 1), 0);
    controller = NavController::Passive;
    paused = false;
    control_now = false;
    push_mm_s = drive_mm_s = 0.0;
    held_at_bound = false;
    bend_x = bend_y = 0.0;
    error.clear();
    trajectory = ChainTrajectory{};
    trajectory.links = N;
    manual_path = sim::DuctPath{};
  }

  double insertion_mm() const { return simulation->q()[0] * 1e3; }

  // The forward kinematics of the current state (the simulation's data are the last step's start).
  const sim::ChainData& current_kinematics() const {
    sim::forward_kinematics(model.chain, *kinematics, simulation->q(), simulation->qd());
    return *kinematics;
  }

  Vec3 tip_mm(const sim::ChainData& d) const {
    const int N = model.chain.n_links;
    return (d.world_p[N] + d.world_R[N].col(2) * model.chain.length_m[N]) * 1e3;
  }

  // The speed given to the base: the user's, or 0 near a bound of the insertion (see the header).
  void update_drive() {
    double target = push_mm_s;
    if (held_at_bound) target = 0.0;
    else if (push_mm_s != 0.0) {
      const double s = insertion_mm();
      const double v = std::abs(simulation->qd()[0]) * 1e3;
      const double stop_mm = v * (0.5 * options.insertion_ramp_s + sim_options.dt_s);
      const bool at_bound = push_mm_s < 0.0 ? s <= stop_mm : s >= max_insertion_mm - stop_mm;
      if (at_bound) {
        held_at_bound = true;
        target = 0.0;
      }
    }
    if (target != drive_mm_s) {
      simulation->set_insertion_speed(target * 1e-3);
      drive_mm_s = target;
    }
  }

  void start_manual() {
    // The path starts with where the links are: each link's distal end at the arc it has (the
    // insertion less the length of chain beyond it), then the tip at the insertion.
    const sim::ChainData& d = current_kinematics();
    const int N = model.chain.n_links;
    manual_path = sim::DuctPath{};
    manual_path.entry_tangent = entry.tangent;
    manual_path.points_mm.push_back(entry.source_mm);
    manual_path.arc_mm.push_back(0.0);
    const double s = insertion_mm();
    double beyond_mm = 0.0;
    std::vector<std::pair<double, Vec3>> behind;
    for (int b = N; b >= 1; --b) {
      const Vec3 distal = (d.world_p[b] + d.world_R[b].col(2) * model.chain.length_m[b]) * 1e3;
      behind.emplace_back(s - beyond_mm, distal);
      beyond_mm += model.chain.length_m[b] * 1e3;
    }
    std::reverse(behind.begin(), behind.end());
    for (const auto& [arc, p] : behind)
      if (arc >= manual_path.arc_mm.back() + kManualPathStepMm) {
        manual_path.points_mm.push_back(p);
        manual_path.arc_mm.push_back(arc);
      }
    for (int j : {head_x, head_y})
      if (j > 0) orders[j] = simulation->q()[j];
  }

  // Follow-the-leader: the tip recorded as the insertion grows; pulling back drops what lies
  // beyond the insertion.
  void trace_head() {
    const double s = insertion_mm();
    while (manual_path.arc_mm.size() > 1 && manual_path.arc_mm.back() > s + kManualPathStepMm) {
      manual_path.arc_mm.pop_back();
      manual_path.points_mm.pop_back();
    }
    if (s >= manual_path.arc_mm.back() + kManualPathStepMm) {
      manual_path.points_mm.push_back(tip_mm(current_kinematics()));
      manual_path.arc_mm.push_back(s);
    }
  }

  void control() {
    const sim::Simulation& s = *simulation;
    const double period_s = static_cast<double>(control_every) * sim_options.dt_s;
    switch (controller) {
      case NavController::Passive: break;
      case NavController::Follow:
        sim::follow_orders(s.model(), follow_path, s.q()[0], orders);
        simulation->set_joint_orders(orders);
        break;
      case NavController::Agents: {
        agents->update(s.contact().body_normal_force_local_N, s.q(), period_s, orders, engaged);
        const sim::ChainData& d = s.data();
        for (int b = 1; b <= model.chain.n_links; ++b)
          if (sim::past_entry_m(model.contact, d.world_p[b]) < 0.0) engaged[static_cast<std::size_t>(b)] = 0;
        simulation->set_joint_orders(orders, engaged);
        break;
      }
      case NavController::Manual: {
        trace_head();
        const Eigen::VectorXd head = orders;
        sim::follow_orders(s.model(), manual_path, s.q()[0], orders);
        auto steer = [&](int j, double command) {
          if (j == 0) return;
          const double limit = model.joints[static_cast<std::size_t>(j)].limit_rad;
          const double step = options.bend_rate_per_s * limit * period_s;
          orders[j] = head[j] + std::clamp(command * limit - head[j], -step, step);
        };
        steer(head_x, bend_x);
        steer(head_y, bend_y);
        simulation->set_joint_orders(orders);
        break;
      }
    }
  }

  void sample() {
    const sim::Simulation& s = *simulation;
    const int N = model.chain.n_links;
    for (int j = 1; j <= N; ++j) {
      angles[static_cast<std::size_t>(j - 1)] = s.q()[j] * 180.0 / std::numbers::pi;
      forces[static_cast<std::size_t>(j - 1)] = s.contact().body_normal_force_N[static_cast<std::size_t>(j)];
    }
    trajectory.append(s.time_s(), s.q()[0] * 1e3, angles.data(), forces.data());
    if (wall) {
      const sim::MovingWall::State w = wall->at(s.time_s());
      trajectory.append_wall(w.offset_mm.data(), w.scale);
    }
  }

  // One fixed step; a divergence stops the session.
  void step_once() {
    try {
      const long k = simulation->steps();
      update_drive();
      if (control_now || k % control_every == 0) control();
      control_now = false;
      simulation->step();
      const long done = simulation->steps();
      if (done == 1 || done % sample_every == 0) sample();
    } catch (const sim::SimulationError& e) {
      error = e.what();
    }
  }
};

Session::Session(const SessionInputs& inputs, const SessionOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  if (!inputs.grid || !inputs.centreline) throw std::invalid_argument("Session: grid and centreline are required");
  validate_navigation_options(options, "session");
  m.inputs = inputs;
  m.options = options;
  m.model = sim::model_from_design(inputs.design, "design");
  const double link_radius_mm = 0.5 * inputs.design.links.diameter_mm;
  // The whole chain may go in, as far as the duct's longest path allows.
  sim::DuctEntry probe = sim::duct_entry(*inputs.centreline, *inputs.grid, 0.0, link_radius_mm, inputs.where);
  m.max_insertion_mm = std::min(chain_length_mm(inputs.design), probe.longest_path_mm);
  m.entry = probe;
  sim::place_at_entry(m.model, m.entry);
  if (inputs.target_mm) {
    const double phi = inputs.grid->distance(*inputs.target_mm);
    if (!(phi < 0.0))
      fail(inputs.where, "target", "lies outside the grid's lumen (signed distance " + std::to_string(phi) + " mm)");
    if (!(inputs.target_radius_mm > 0.0) || !std::isfinite(inputs.target_radius_mm))
      fail(inputs.where, "target_radius_mm", "must be a finite positive distance in mm");
  }
  if (inputs.motion) {
    m.wall.emplace(*inputs.motion, *inputs.grid, *inputs.centreline);
    const Eigen::Vector3d entry_mm = m.model.contact.entry_point_m * 1e3;
    m.wall->set_entry(entry_mm, m.entry.tangent);
    // A session has no set duration; the entry is checked over the motion's first minute.
    sim::check_entry_stays_in_lumen(*m.wall, entry_mm, 60.0);
  }
  sim::SimulationOptions& so = m.sim_options;
  so.integrator = sim::Integrator::Implicit;
  so.dt_s = options.dt_s > 0.0 ? options.dt_s : sim::implicit_time_step(m.model);
  so.quiet_step_s = 0.0;  // fixed steps: a step is the unit of time
  so.grid = inputs.grid;
  so.wall = m.wall ? &*m.wall : nullptr;
  so.base = sim::BaseDrive::Speed;
  so.insertion_speed_m_s = 0.0;
  so.insertion_ramp_s = options.insertion_ramp_s;
  so.max_insertion_force_N = inputs.design.base.max_insertion_force_N;
  m.control_every = std::max(1L, std::lround(options.control_period_s / so.dt_s));
  m.sample_every = std::max(1L, std::lround(options.sample_period_s / so.dt_s));
  m.follow_path = inputs.target_mm ? sim::path_to_point(*inputs.centreline, *inputs.target_mm, &m.entry.tangent)
                                   : sim::farthest_path(*inputs.centreline, &m.entry.tangent);
  sim::blend_path_start(m.follow_path, m.entry.tangent, m.entry.start_span_mm);
  std::tie(m.head_x, m.head_y) = head_joints(m.model.chain);
  m.agents.emplace(m.model);
  m.kinematics.emplace(m.model.chain);
  m.angles.assign(static_cast<std::size_t>(m.model.chain.n_links), 0.0);
  m.forces.assign(static_cast<std::size_t>(m.model.chain.n_links), 0.0);
  m.start();
}

Session::~Session() = default;

void Session::apply(const Command& c) {
  Impl& m = *impl_;
  const LoggedCommand logged{step(), time_s(), c};
  m.log.push_back(logged);
  if (m.observer) m.observer->on_command(*this, logged);
  m.last_seq = c.seq;
  if (c.kind == Command::Kind::Reset) {
    m.start();
    return;
  }
  if (!m.error.empty()) return;
  switch (c.kind) {
    case Command::Kind::Push:
      // A push inwards from a bound (or a new speed of any sign) re-arms the bound check.
      m.push_mm_s = c.speed_mm_s;
      m.held_at_bound = false;
      // Sent again at the next step even when unchanged: that clears a stall.
      m.drive_mm_s = std::numeric_limits<double>::quiet_NaN();
      break;
    case Command::Kind::Pause: m.paused = true; break;
    case Command::Kind::Resume: m.paused = false; break;
    case Command::Kind::Controller:
      if (c.controller == m.controller) break;
      m.controller = c.controller;
      m.control_now = true;
      if (c.controller == NavController::Passive) m.simulation->set_passive();
      if (c.controller == NavController::Agents) m.agents->reset();
      if (c.controller == NavController::Manual) m.start_manual();
      break;
    case Command::Kind::Bend:
      m.bend_x = c.bend_x;
      m.bend_y = c.bend_y;
      break;
    case Command::Kind::Reset: break;
  }
}

void Session::advance_to(double t) {
  Impl& m = *impl_;
  if (!std::isfinite(t)) throw std::invalid_argument("Session::advance_to: the time must be finite");
  while (!m.paused && m.error.empty() && m.simulation->time_s() < t) m.step_once();
  if (m.observer) m.observer->on_advanced(*this);
}

void Session::advance_steps(long n) {
  Impl& m = *impl_;
  for (long i = 0; i < n && !m.paused && m.error.empty(); ++i) m.step_once();
  if (m.observer) m.observer->on_advanced(*this);
}

double Session::time_s() const { return impl_->simulation->time_s(); }
long Session::step() const { return impl_->simulation->steps(); }
double Session::dt_s() const { return impl_->sim_options.dt_s; }
double Session::max_insertion_mm() const { return impl_->max_insertion_mm; }
bool Session::paused() const { return impl_->paused; }
NavController Session::controller() const { return impl_->controller; }
const std::string& Session::error() const { return impl_->error; }
const ChainTrajectory& Session::trajectory() const { return impl_->trajectory; }
const std::vector<LoggedCommand>& Session::log() const { return impl_->log; }
const SessionInputs& Session::inputs() const { return impl_->inputs; }
const SessionOptions& Session::options() const { return impl_->options; }
const ChainDesign& Session::design() const { return impl_->inputs.design; }
const sim::SimulationModel& Session::model() const { return impl_->model; }
const sim::DuctEntry& Session::entry() const { return impl_->entry; }
void Session::set_observer(SessionObserver* observer) { impl_->observer = observer; }

Snapshot Session::snapshot() const {
  const Impl& m = *impl_;
  const sim::Simulation& s = *m.simulation;
  const sim::ChainData& d = m.current_kinematics();
  const int N = m.model.chain.n_links;
  Snapshot r;
  r.time_s = s.time_s();
  r.step = s.steps();
  r.insertion_mm = s.q()[0] * 1e3;
  r.speed_mm_s = s.qd()[0] * 1e3;
  r.controller = m.controller;
  r.paused = m.paused;
  r.links.resize(static_cast<std::size_t>(N));
  for (int b = 1; b <= N; ++b) {
    LinkState& l = r.links[static_cast<std::size_t>(b - 1)];
    l.proximal_mm = d.world_p[b] * 1e3;
    l.distal_mm = (d.world_p[b] + d.world_R[b].col(2) * m.model.chain.length_m[b]) * 1e3;
    l.force_N = s.contact().body_normal_force_N[static_cast<std::size_t>(b)];
    r.max_link_force_N = std::max(r.max_link_force_N, l.force_N);
  }
  r.head_tip_mm = r.links.back().distal_mm;
  r.head_axes = d.world_R[N];
  r.total_force_N = s.contact().total_normal_force_N;
  r.sma_energy_J = s.sma_energy_J();
  r.max_penetration_mm = s.contact().max_penetration_m * 1e3;
  if (m.inputs.target_mm) {
    r.target_distance_mm = (r.head_tip_mm - *m.inputs.target_mm).norm();
    r.target_reached = *r.target_distance_mm <= m.inputs.target_radius_mm;
  }
  r.warning = r.max_link_force_N > m.options.warn_force_N;
  if (m.wall) {
    const sim::MovingWall::State w = m.wall->at(s.time_s());
    r.wall_offset_mm = w.offset_mm;
    r.radius_scale = 1.0 + w.scale;
  }
  r.last_seq = m.last_seq;
  r.error = m.error;
  return r;
}

}  // namespace endoproto::nav
