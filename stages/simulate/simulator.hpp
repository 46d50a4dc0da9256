// Simulation: one run of a SimulationModel (constant) with its mutable state and preallocated
// workspace (MuJoCo's mjModel / mjData split); step() allocates nothing.
//
// State y = (q, qd, T_1, T_2): q = (s, theta_1 .. theta_N) with s the insertion (m) and theta_j
// the pin angles (rad), qd their rates, T_1 and T_2 the temperatures (C) of the two springs of
// every joint. Hysteresis memories (SmaPhaseState) and the servo integrators are updated once per
// accepted step, not inside the Runge-Kutta stages.
//
// Joint torque (N m), per joint j:
//   sheath     -k theta - c theta_dot
//   stop       -k_lim (theta - lim) beyond +lim, -k_lim (theta + lim) beyond -lim
//   SMA        tau = a (F_1 - F_2), spring extensions delta_1 = prestrain - a theta,
//              delta_2 = prestrain + a theta, F_i = max(0, k(xi_i) (delta_i - xi_i delta_L)).
//              Spring 1 shortens as theta grows, so heating spring 1 drives theta positive; the
//              sign follows from tau = -dU/dtheta of the springs' energy. The springs pull
//              through their anchors and cannot push: a spring shorter than its stress-free
//              length is slack (F = 0).
// Heating powers come from the controller at the start of the step and are held over it
// (zero-order hold, as a digital controller does). Joint servo (follow and agents): signed
// command u = kp e + ki integral(e), e = order - theta; spring 1 gets clamp(u, 0, P_max),
// spring 2 gets clamp(-u, 0, P_max): power always goes to the spring that reduces the error and
// the other is unpowered. A wire at A_f + overheat_margin_C or hotter gets at most the power that
// holds it there. Anti-windup: the integral stops while the command is saturated (at P_max or at
// that cap) in the direction of the error.
// Base: held (s fixed), driven at a speed (prescribed, the speed ramped from the current value
// to the commanded one with a half-cosine over `insertion_ramp_s`, so the acceleration stays
// bounded), or pushed by a force. A prescribed drive whose force exceeds max_insertion_force_N
// stalls: its speed ramps to zero and the stall time is kept.
// Integrators (SimulationOptions::integrator; duct runs use Implicit):
//   RK4           classical, the default; stable for undamped modes up to |omega dt| = 2.8 (RK2
//                 amplifies every undamped mode and needs a smaller step).
//   SemiImplicit  first order: joint damping implicit through ABA with an armature h C, then
//                 symplectic Euler; springs explicit (stable for omega h < 2).
//   Implicit      linearly implicit (Rosenbrock-Euler) in the velocities, first order: every
//                 spring and damper (sheath, stops, taut SMA springs, contact points with their
//                 regularised friction, link pairs) linearised at the step's start into K and D,
//                 then (M + h D + h^2 K) dv = h (f - h K qd), qd += dv, q += h qd, solved in O(N)
//                 by the articulated-body recursions (dynamics.hpp, solve_joint_space), so the
//                 penalty contact's stiff modes no longer bound the step. Its step,
//                 implicit_time_step (5e-4 s), is set by accuracy against RK4 (scripts/study-step;
//                 the figures are in the README); it damps light brief touches.
// Quiet steps (quiet_step_s, advance()): where nothing is near a wall or another link, no joint
// is driven and the accelerations change slowly, a step may span several dt_s. The broad
// phases' clearance bounds how far any point may move before it can touch: a long step is taken
// only if the fastest material point covers less than that, so contact always begins within a
// step of dt_s; the local error bounds compare 1/2 h^2 times the change of the accelerations
// (and temperature rates) over the last two steps with quiet_velocity_tolerance_rad_s (and
// _temperature_tolerance_C). The insertion's speed ramp and a driven joint take steps of dt_s.
// Link-versus-link collision (self_collision.hpp) adds its pair forces when the model enables it.
// Divergence (non-finite state, kinetic energy beyond that of the whole chain moving at
// max_speed_m_s, a contact point deeper than the link radius, two links overlapping by more than
// the link radius) throws SimulationError, whose message names the time, the link and the cause.
// Frames: world = project frame in metres (LPS mm / 1000); the grid is sampled in LPS mm.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "formats/distance_grid.hpp"
#include "stages/simulate/chain_data.hpp"
#include "stages/simulate/contact.hpp"
#include "stages/simulate/integrators.hpp"
#include "stages/simulate/model_from_design.hpp"
#include "stages/simulate/self_collision.hpp"

namespace endoproto::sim {

enum class Integrator { RK2, RK4, SemiImplicit, Implicit };
enum class BaseDrive { Held, Speed, Force };

// "rk2", "rk4", "semi-implicit", "implicit"; nullopt for any other name.
std::optional<Integrator> parse_integrator(std::string_view name);
const char* integrator_name(Integrator integrator);

struct SimulationOptions {
  Integrator integrator = Integrator::RK4;
  double dt_s = 1e-4;
  Vec3 gravity_world = Vec3::Zero();  // m/s^2
  BaseDrive base = BaseDrive::Held;
  double insertion_speed_m_s = 0.0;  // BaseDrive::Speed
  double insertion_force_N = 0.0;    // BaseDrive::Force
  double insertion_ramp_s = 0.05;
  double max_insertion_force_N = std::numeric_limits<double>::infinity();  // Speed: stall above
  const DistanceGrid* grid = nullptr;  // no contact when null; must outlive the Simulation
  // A moving duct (with grid, the imaged one): the contact takes the wall at each stage's time,
  // and the quiet steps' clearance allows for the wall's largest speed. Must outlive the
  // Simulation; null: the grid stands still.
  const MovingWall* wall = nullptr;
  double max_speed_m_s = 10.0;         // energy blow-up bound
  // Implicit only: the longest step (s, a whole number of dt_s) that advance() may take while
  // the chain is quiet (see advance()); at most dt_s: every step is dt_s.
  double quiet_step_s = 0.0;
  // Quiet steps' local error bounds: 1/2 h^2 times the rate of change of the joint
  // accelerations (rad/s; m/s for an insertion pushed by a force) and of the springs'
  // temperature rates (C), both estimated from the last two steps (none after set_state or
  // set_passive).
  double quiet_velocity_tolerance_rad_s = 1e-4;
  double quiet_temperature_tolerance_C = 1e-2;
};

class SimulationError : public std::runtime_error {
 public:
  SimulationError(double time_s, int link, const std::string& cause);
  double time_s() const { return time_s_; }
  int link() const { return link_; }  // 1..N, 0 for the carriage, -1 unknown
  const std::string& cause() const { return cause_; }

 private:
  double time_s_;
  int link_;
  std::string cause_;
};

class Simulation {
 public:
  Simulation(const SimulationModel& model, const SimulationOptions& options);

  // Joint orders (rad), N + 1 entries with [0] unused; turns the servo on. Copies, no allocation.
  void set_joint_orders(const Eigen::VectorXd& orders_rad);
  // The same, with the joints to drive: a joint whose `engaged` entry is 0 gets no power and its
  // servo integral restarts from zero (left to its springs, as under set_passive). N + 1 entries.
  void set_joint_orders(const Eigen::VectorXd& orders_rad, const std::vector<char>& engaged);
  void set_passive();  // no heating power at all
  // BaseDrive::Speed: a new commanded speed (m/s), ramped from the current speed command over
  // insertion_ramp_s from now, as at the start; clears a stall (the stall time is kept). At time 0
  // on a new simulation it is the same as options.insertion_speed_m_s.
  void set_insertion_speed(double speed_m_s);
  // Replaces q and qd (sizes N + 1), e.g. for an initial pose.
  void set_state(const Eigen::VectorXd& q, const Eigen::VectorXd& qd);

  // One step of options.dt_s. Throws SimulationError on divergence.
  void step() { advance(1); }
  // One step of m * options.dt_s, 1 <= m <= max_steps, and returns m. m > 1 only with the
  // implicit integrator and a quiet_step_s above dt_s, when the chain is quiet at the step's
  // start: no joint driven by its servo (a digital controller, sampled every dt_s); no point or
  // link pair in contact, and every point and link pair farther from a wall or another link
  // (the broad phases' clearance) than the fastest material point of the chain would move over
  // the step; and the step's local error estimates (see quiet_velocity_tolerance_rad_s) within
  // their bounds. Callers that sample or control at fixed times pass the number of dt_s steps
  // left to the next one.
  int advance(long max_steps);

  const SimulationModel& model() const { return model_; }
  const SimulationOptions& options() const { return options_; }
  double time_s() const { return time_; }
  long steps() const { return steps_; }
  Eigen::Ref<const Eigen::VectorXd> q() const { return y_.head(nb_); }
  Eigen::Ref<const Eigen::VectorXd> qd() const { return y_.segment(nb_, nb_); }
  double temperature_C(int joint, int spring) const;  // joint 1..N, spring 1 or 2
  double martensite_fraction(int joint, int spring) const;
  double power_W(int joint, int spring) const;
  const Eigen::VectorXd& joint_orders() const { return orders_; }
  bool servo_on() const { return servo_on_; }
  // Contact, drive force and kinetic energy at the start of the last step.
  const ContactSummary& contact() const { return contact_; }
  const SelfCollisionSummary& self_contact() const { return self_contact_; }
  double drive_force_N() const { return drive_force_; }
  double kinetic_energy_J() const { return kinetic_energy_; }
  double sma_energy_J() const { return sma_energy_; }  // integral of all heating powers
  bool stalled() const { return stalled_; }
  double stall_time_s() const { return stall_time_; }
  const ChainData& data() const { return data_; }
  const std::vector<InteractionPoint>& interaction_points() const { return points_; }

 private:
  void derivative(double t, const Eigen::VectorXd& y, Eigen::VectorXd& dydt,
                  const double* armature = nullptr);
  // Joint torques into tau_ (tau_[0] the carriage force), temperature rates into dydt; with
  // `linearise`, each joint's stiffness -dtau/dtheta and damping -dtau/dtheta_dot into
  // joint_k_ and joint_c_ (the SMA springs' temperature dependence left explicit).
  void joint_forces(const Eigen::VectorXd& y, Eigen::VectorXd& dydt, bool linearise);
  // Returns the number of dt_s steps taken.
  int implicit_step(int max_steps);
  // The step multiple the quiet test allows (1 when the chain is not quiet).
  int quiet_steps(int max_steps) const;
  void update_servo(double dt);
  void check_state();
  double speed_command(double t, double* accel) const;

  SimulationModel model_;
  SimulationOptions options_;
  int n_ = 0, nb_ = 0;
  ChainData data_;
  RungeKuttaWorkspace rk_;
  std::vector<InteractionPoint> points_;
  Eigen::VectorXd y_;
  Eigen::VectorXd q_, qd_, tau_;  // stage scratch
  std::vector<double> armature_;   // N + 1: h * joint damping (SemiImplicit), h c + h^2 k (Implicit)
  Eigen::VectorXd joint_k_, joint_c_, rhs_, dv_;  // N + 1, Implicit
  // Implicit: the last two steps' accelerations (N + 1) and temperature rates (2 N), their
  // sizes, and how fast they changed (per s) between the two; `rates_known_` counts the steps
  // that filled them (2: both known).
  Eigen::VectorXd accel_, accel_last_, temperature_rate_, temperature_rate_last_;
  double h_last_ = 0.0, accel_change_ = 0.0, temperature_rate_change_ = 0.0;
  int rates_known_ = 0;
  std::vector<Mat6> body_matrix_;                       // N + 1, Implicit: I + h D + h^2 K
  std::vector<char> body_matrix_modified_;              // N + 1: body_matrix_ differs from I
  std::vector<SmaPhaseState> phase1_, phase2_;  // N + 1
  Eigen::VectorXd power1_, power2_;             // N + 1, held over the step
  Eigen::VectorXd orders_, integral_;           // N + 1
  bool servo_on_ = false;
  std::vector<char> engaged_;  // N + 1
  ContactSummary contact_, contact_scratch_;
  ContactCache contact_cache_;
  std::unique_ptr<SelfCollision> self_collision_;  // null when the model disables it
  SelfCollisionSummary self_contact_, self_contact_scratch_;
  double time_ = 0.0;
  long steps_ = 0;
  int stage_ = 0;
  double drive_force_ = 0.0, kinetic_energy_ = 0.0, sma_energy_ = 0.0;
  double total_mass_ = 0.0;
  // Speed profile: from v_from at t_from to v_to after the ramp.
  double v_from_ = 0.0, v_to_ = 0.0, t_from_ = 0.0;
  bool stalled_ = false;
  double stall_time_ = -1.0;
};

}  // namespace endoproto::sim

namespace endoproto::sim {

// A step that keeps the integrator stable on the model's stiffest modes, with a factor 2 of
// margin: each link's joint damping (real eigenvalue c / I; not for SemiImplicit, which takes
// it implicitly), its stop, sheath and SMA springs (sqrt(k / I)), and the contact points of one
// link (sqrt(n k / m)), where I is half the link's inertia about its joint (the relative mode of
// two light links) and m its mass. Capped at 1e-4 s.
double stable_time_step(const SimulationModel& model, bool with_contact,
                        Integrator integrator = Integrator::RK4);
// The Implicit integrator's step, set by accuracy rather than stability: 5e-4 s.
double implicit_time_step(const SimulationModel& model);
// The duct runs' quiet step (SimulationOptions::quiet_step_s) with the Implicit integrator:
// 5e-3 s, ten implicit steps: the controllers' period, half the samples' (10 ms). Measured by
// scripts/study-step: the sample cases' and the benchmark's runs keep the figures of fixed
// steps (see the Implicit notes above).
double quiet_time_step(const SimulationModel& model);

}  // namespace endoproto::sim
