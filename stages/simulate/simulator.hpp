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
// Integrators: RK4 is SimulationOptions' default (and --step-order's); duct runs use Implicit.
// The stiffest modes (contact points, joint stops, light head links) are undamped or lightly
// damped oscillations; the classical RK4's stability region holds
// the imaginary axis up to |omega dt| = 2.8, while Heun's RK2 has no part of the imaginary axis
// and slowly amplifies every undamped mode, so RK2 needs a smaller step for the same run.
// SemiImplicit: first order, for chains of light links whose sheath damping makes the explicit
// schemes stiff (real eigenvalue c / I of a link of a few milligram-square-centimetres): joint
// damping is taken implicitly, (M + h C) qdd = tau(q, qd) - bias through ABA with an armature
// h C, then qd += h qdd, q += h qd (symplectic Euler), temperatures by explicit Euler. Springs
// (sheath, stops, SMA, contact) stay explicit, stable for omega h < 2.
// Implicit: linearly implicit (Rosenbrock-Euler) in the velocities, first order, the default of
// duct runs. Every spring and damper is linearised at the step's start: K = -df/dq and
// D = -df/dqd from the sheath, the stops, the taut SMA springs (a^2 k(xi)), the contact points
// (dfn/ddelta n n^T and dfn/ddelta_dot n n^T, and the regularised friction's velocity
// derivative at a fixed normal force) and the link-versus-link pairs (each link as if the other
// stood still); then (M + h D + h^2 K) dv = h (f - h K qd), qd += dv, q += h qd, temperatures
// by explicit Euler. The matrix is solved in O(N) by the articulated-body recursions with the
// body matrices I + h D_b + h^2 K_b (dynamics.hpp, solve_joint_space), so a step costs about one
// derivative evaluation plus one ABA, and the penalty contact's stiff modes (n k / m of a light
// link, c n / m) no longer bound the step. Its step, 5e-4 s (implicit_time_step), is set by
// accuracy against RK4 at its stable step (2e-5 s), measured by scripts/study-step on the sample
// cases' runs (aorta and S-tube, 10 links, each controller) and the benchmark's (aorta, 31
// links): the depth reached is the same, joint angles stay within 0.06 to 2.8 degrees of the
// reference (the aorta's chain slides along the wall, where small differences grow), the
// deviation from the centreline within 6 %; the contact forces of these runs are light brief
// touches (peaks of 3 to 50 mN), and the scheme damps them: peak force 4 to 66 % off, mean
// force and impulse 0.2 to 68 % off. Halving the step (2.5e-4 s) brings the forces within
// 23 %; doubling it (1e-3 s) takes them up to 88 %. The same one-stage scheme with the matrix
// M + g h D + g^2 h^2 K and q += h (qd + g dv) at g = 1/2 (the linearised trapezoid, second
// order, A- but not L-stable) was measured too: closer at 5e-4 s on most figures (joint angles
// within 0.05 to 1.1 degrees, forces 0.01 to 79 %), but at 1e-3 s no better than this scheme
// at 5e-4 s (peak forces up to 112 %), so it would not buy the larger step. The lightly damped
// oscillations of the Figure 4 experiment are damped by the scheme; --step-order keeps RK4.
// Quiet steps (quiet_step_s, advance()): where nothing is near a wall or another link, no joint
// is driven and the accelerations change slowly, a step may span several dt_s. The broad
// phases' clearance (ContactSummary::clearance_m, SelfCollisionSummary::clearance_m) bounds how
// far any point may move before it can touch; a long step is taken only if the fastest
// material point covers less than that, so contact always begins within a step of dt_s. The
// error bounds compare 1/2 h^2 times the change of the accelerations (and temperature rates)
// over the last two steps with quiet_velocity_tolerance_rad_s (and _temperature_tolerance_C).
// The insertion's speed ramp and a driven joint (its servo samples every dt_s) take steps of
// dt_s. Measured by scripts/study-step with quiet steps of up to 2.5e-3, 4e-3 and 5e-3 s (the
// duct runs' default, quiet_time_step): every figure of every case and controller is the fixed
// steps' to the four digits printed (the passive pushes' peak force to 1e-10 relative), but
// one: the aorta passive run's deviation from the centreline, 5.57 % off RK4 instead of 5.62 %.
// The benchmark's passive push takes 2319 steps instead of 5000 at 5e-3 s (2583 at 2.5e-3 s);
// follow and agents drive their joints and gain nothing.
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
