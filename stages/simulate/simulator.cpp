#include "stages/simulate/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "stages/simulate/dynamics.hpp"

namespace endoproto::sim {

std::optional<Integrator> parse_integrator(std::string_view name) {
  for (Integrator i : {Integrator::RK2, Integrator::RK4, Integrator::SemiImplicit, Integrator::Implicit})
    if (name == integrator_name(i)) return i;
  return std::nullopt;
}

const char* integrator_name(Integrator integrator) {
  switch (integrator) {
    case Integrator::RK2: return "rk2";
    case Integrator::RK4: return "rk4";
    case Integrator::SemiImplicit: return "semi-implicit";
    case Integrator::Implicit: return "implicit";
  }
  return "?";
}

static std::string error_text(double t, int link, const std::string& cause) {
  char head[96];
  std::snprintf(head, sizeof head, "simulation diverged at t = %.6f s, link %d: ", t, link);
  return head + cause;
}

SimulationError::SimulationError(double time_s, int link, const std::string& cause)
    : std::runtime_error(error_text(time_s, link, cause)), time_s_(time_s), link_(link), cause_(cause) {}

Simulation::Simulation(const SimulationModel& model, const SimulationOptions& options)
    : model_(model), options_(options), n_(model.chain.n_links), nb_(model.chain.dofs()),
      data_(model_.chain) {
  model_.chain.gravity_world = options_.gravity_world;
  const Eigen::Index ny = 2 * nb_ + 2 * n_;
  rk_.resize(ny);
  y_ = Eigen::VectorXd::Zero(ny);
  for (int j = 1; j <= n_; ++j) {
    y_[2 * nb_ + (j - 1)] = model_.sma[j].spring.ambient_C;
    y_[2 * nb_ + n_ + (j - 1)] = model_.sma[j].spring.ambient_C;
  }
  q_.setZero(nb_);
  qd_.setZero(nb_);
  tau_.setZero(nb_);
  phase1_.resize(static_cast<size_t>(nb_));
  phase2_.resize(static_cast<size_t>(nb_));
  for (int j = 1; j <= n_; ++j) {
    // Below A_s after cooling through M_f: fully martensitic at body temperature.
    phase1_[j] = sma_initial_state(model_.sma[j].spring.ambient_C, 1.0);
    phase2_[j] = phase1_[j];
  }
  power1_.setZero(nb_);
  power2_.setZero(nb_);
  armature_.assign(static_cast<size_t>(nb_), 0.0);
  for (int j = 1; j <= n_; ++j) armature_[j] = options_.dt_s * model_.joints[j].damping_Nms_rad;
  joint_k_.setZero(nb_);
  joint_c_.setZero(nb_);
  rhs_.setZero(nb_);
  dv_.setZero(nb_);
  accel_.setZero(nb_);
  accel_last_.setZero(nb_);
  temperature_rate_.setZero(2 * n_);
  temperature_rate_last_.setZero(2 * n_);
  body_matrix_ = model_.chain.spatial_inertia;
  body_matrix_modified_.assign(static_cast<size_t>(nb_), 0);
  orders_.setZero(nb_);
  integral_.setZero(nb_);
  engaged_.assign(static_cast<size_t>(nb_), 1);
  contact_.body_normal_force_N.assign(static_cast<size_t>(nb_), 0.0);
  contact_scratch_.body_normal_force_N.assign(static_cast<size_t>(nb_), 0.0);
  contact_.body_normal_force_local_N.assign(static_cast<size_t>(nb_), Vec3::Zero());
  contact_scratch_.body_normal_force_local_N.assign(static_cast<size_t>(nb_), Vec3::Zero());
  if (options_.grid) points_ = make_interaction_points(model_.chain, model_.rings_per_link, model_.points_per_ring);
  if (model_.self_collision.enabled && n_ >= 3)
    self_collision_ = std::make_unique<SelfCollision>(model_.chain, model_.self_collision);
  for (double m : model_.chain.mass_kg) total_mass_ += m;
  if (options_.base == BaseDrive::Speed) v_to_ = options_.insertion_speed_m_s;
}

void Simulation::set_joint_orders(const Eigen::VectorXd& orders_rad) {
  orders_ = orders_rad;
  std::fill(engaged_.begin(), engaged_.end(), 1);
  servo_on_ = true;
}

void Simulation::set_joint_orders(const Eigen::VectorXd& orders_rad, const std::vector<char>& engaged) {
  orders_ = orders_rad;
  std::copy(engaged.begin(), engaged.begin() + static_cast<std::ptrdiff_t>(engaged_.size()), engaged_.begin());
  servo_on_ = true;
}

void Simulation::set_passive() {
  servo_on_ = false;
  rates_known_ = 0;  // the heating stops: the rates' history no longer applies
  power1_.setZero();
  power2_.setZero();
  integral_.setZero();
}

void Simulation::set_insertion_speed(double speed_m_s) {
  double a = 0.0;
  v_from_ = speed_command(time_, &a);
  v_to_ = speed_m_s;
  t_from_ = time_;
  stalled_ = false;
}

void Simulation::set_state(const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
  rates_known_ = 0;
  y_.head(nb_) = q;
  y_.segment(nb_, nb_) = qd;
  v_from_ = v_to_ = qd[0];
  if (options_.base == BaseDrive::Speed) v_to_ = options_.insertion_speed_m_s;
  t_from_ = time_;
}

double Simulation::temperature_C(int joint, int spring) const {
  return y_[2 * nb_ + (spring == 1 ? 0 : n_) + (joint - 1)];
}

double Simulation::martensite_fraction(int joint, int spring) const {
  return (spring == 1 ? phase1_ : phase2_)[joint].xi;
}

double Simulation::power_W(int joint, int spring) const {
  return spring == 1 ? power1_[joint] : power2_[joint];
}

double Simulation::speed_command(double t, double* accel) const {
  const double T = options_.insertion_ramp_s;
  const double x = T > 0.0 ? (t - t_from_) / T : 1.0;
  if (x >= 1.0 || x < 0.0) {
    *accel = 0.0;
    return x < 0.0 ? v_from_ : v_to_;
  }
  const double pi = std::numbers::pi;
  *accel = (v_to_ - v_from_) * 0.5 * pi / T * std::sin(pi * x);
  return v_from_ + (v_to_ - v_from_) * 0.5 * (1.0 - std::cos(pi * x));
}

void Simulation::joint_forces(const Eigen::VectorXd& y, Eigen::VectorXd& dydt, bool linearise) {
  const int iT1 = 2 * nb_, iT2 = 2 * nb_ + n_;
  tau_[0] = options_.base == BaseDrive::Force ? options_.insertion_force_N : 0.0;
  for (int j = 1; j <= n_; ++j) {
    const JointParams& jp = model_.joints[j];
    const SmaJointParams& sp = model_.sma[j];
    const double th = y[j], thd = y[nb_ + j];
    double tau = -jp.stiffness_Nm_rad * th - jp.damping_Nms_rad * thd;
    double k = jp.stiffness_Nm_rad;
    if (th > jp.limit_rad) tau -= jp.limit_stiffness_Nm_rad * (th - jp.limit_rad);
    else if (th < -jp.limit_rad) tau -= jp.limit_stiffness_Nm_rad * (th + jp.limit_rad);
    if (std::abs(th) > jp.limit_rad) k += jp.limit_stiffness_Nm_rad;
    const double T1 = y[iT1 + j - 1], T2 = y[iT2 + j - 1];
    const double xi1 = sma_martensite_fraction(sp.spring, phase1_[j], T1);
    const double xi2 = sma_martensite_fraction(sp.spring, phase2_[j], T2);
    const double F1 = std::max(0.0, sma_force_N(sp.spring, xi1, sp.prestrain_m - sp.lever_arm_m * th));
    const double F2 = std::max(0.0, sma_force_N(sp.spring, xi2, sp.prestrain_m + sp.lever_arm_m * th));
    tau_[j] = tau + sp.lever_arm_m * (F1 - F2);
    dydt[iT1 + j - 1] = sma_temperature_rate(sp.spring, phase1_[j], T1, power1_[j]);
    dydt[iT2 + j - 1] = sma_temperature_rate(sp.spring, phase2_[j], T2, power2_[j]);
    if (linearise) {
      // A taut spring adds a^2 k(xi) about the joint; a slack one nothing.
      const double a2 = sp.lever_arm_m * sp.lever_arm_m;
      if (F1 > 0.0) k += a2 * sp.spring.stiffness_N_m(xi1);
      if (F2 > 0.0) k += a2 * sp.spring.stiffness_N_m(xi2);
      joint_k_[j] = k;
      joint_c_[j] = jp.damping_Nms_rad;
    }
  }
}

void Simulation::derivative(double t, const Eigen::VectorXd& y, Eigen::VectorXd& dydt,
                            const double* armature) {
  q_ = y.head(nb_);
  qd_ = y.segment(nb_, nb_);
  joint_forces(y, dydt, false);

  for (auto& f : data_.f_ext) f.setZero();
  if (options_.grid || self_collision_) forward_kinematics(model_.chain, data_, q_, qd_);
  // Intermediate stages need the forces only; the summaries describe the step's start.
  if (options_.grid) {
    const WallAtTime wall{options_.wall, options_.wall ? options_.wall->at(t) : MovingWall::State{}};
    accumulate_contact_forces(model_.chain, data_, *options_.grid, points_, model_.contact,
                              stage_ == 0 ? contact_ : contact_scratch_, &contact_cache_,
                              options_.wall ? &wall : nullptr);
  }
  if (self_collision_)
    self_collision_->accumulate(model_.chain, data_, stage_ == 0 ? self_contact_ : self_contact_scratch_);

  double accel = 0.0;
  bool prescribed = true;
  if (options_.base == BaseDrive::Speed) speed_command(t, &accel);
  else if (options_.base == BaseDrive::Force) prescribed = false;
  aba(model_.chain, data_, q_, qd_, tau_, prescribed, accel, armature);
  if (stage_ == 0) {
    drive_force_ = prescribed ? data_.tau[0] : tau_[0];
    kinetic_energy_ = kinetic_energy(model_.chain, data_);
  }
  dydt.head(nb_) = qd_;
  dydt.segment(nb_, nb_) = data_.qdd;
  ++stage_;
}

int Simulation::quiet_steps(int max_steps) const {
  const double dt = options_.dt_s;
  const int cap = std::min(max_steps, static_cast<int>(std::floor(options_.quiet_step_s / dt + 1e-9)));
  if (cap <= 1 || rates_known_ < 2) return 1;
  // The insertion's speed ramp is a commanded transient, stepped as the others are.
  if (options_.base == BaseDrive::Speed && time_ < t_from_ + options_.insertion_ramp_s) return 1;
  // A driven joint is under its servo, a digital controller sampled every dt_s.
  if (servo_on_)
    for (int j = 1; j <= n_; ++j)
      if (engaged_[static_cast<size_t>(j)]) return 1;
  if (contact_.active_points > 0 || contact_.introducer_normal_force_N > 0.0 || self_contact_.active_pairs > 0)
    return 1;
  double clearance = std::numeric_limits<double>::infinity();
  if (options_.grid) clearance = contact_.clearance_m;
  if (self_collision_) clearance = std::min(clearance, self_contact_.clearance_m);
  // The fastest material point: |v_o| + |omega| |p| over the link, |p| <= L + r.
  double speed = 0.0;
  for (int b = 0; b < nb_; ++b) {
    const double reach = model_.chain.length_m[b] + model_.chain.link_radius_m;
    speed = std::max(speed, data_.v[b].tail<3>().norm() + data_.v[b].head<3>().norm() * reach);
  }
  if (options_.wall) speed += options_.wall->max_speed_mm_s() * 1e-3;  // the clearance is to a moving wall
  for (int m = cap; m > 1; --m) {
    const double h = m * dt;
    if (speed * h > clearance) continue;
    const double half_h2 = 0.5 * h * h;
    if (half_h2 * accel_change_ <= options_.quiet_velocity_tolerance_rad_s &&
        half_h2 * temperature_rate_change_ <= options_.quiet_temperature_tolerance_C)
      return m;
  }
  return 1;
}

int Simulation::implicit_step(int max_steps) {
  q_ = y_.head(nb_);
  qd_ = y_.segment(nb_, nb_);
  for (int b = 0; b < nb_; ++b) {
    data_.f_ext[b].setZero();
    if (data_.ext_linearised[b]) {
      data_.K_ext[b].setZero();
      data_.D_ext[b].setZero();
      data_.ext_linearised[b] = 0;
    }
  }
  forward_kinematics(model_.chain, data_, q_, qd_);
  data_.linearise_ext = true;
  if (options_.grid) {
    const WallAtTime wall{options_.wall, options_.wall ? options_.wall->at(time_) : MovingWall::State{}};
    accumulate_contact_forces(model_.chain, data_, *options_.grid, points_, model_.contact, contact_,
                              &contact_cache_, options_.wall ? &wall : nullptr);
  }
  if (self_collision_) self_collision_->accumulate(model_.chain, data_, self_contact_);
  data_.linearise_ext = false;
  const int m = max_steps > 1 ? quiet_steps(max_steps) : 1;
  const double h = m * options_.dt_s;
  update_servo(h);
  joint_forces(y_, rk_.k1, true);

  // Linearly implicit Euler on the velocities: with f(q, qd) the generalised forces, K = -df/dq
  // and D = -df/dqd (their spring and damper parts),
  //   (M + h D + h^2 K) dv = h (f - h K qd),   qd += dv,   q += h qd.
  // The h K qd term enters as body forces -h K_ext v_b (J_b qd = v_b) and the joint springs'
  // h k qd; the bias (Coriolis, gravity, contact): RNEA's body forces at qdd = 0, whose
  // generalised sum the solve's own backward pass forms.
  for (int b = 0; b < nb_; ++b)
    if (data_.ext_linearised[b]) data_.f_ext[b].noalias() -= h * (data_.K_ext[b] * data_.v[b]);
  kinetic_energy_ = bias_forces(model_.chain, data_);
  for (int j = 0; j < nb_; ++j) rhs_[j] = h * (tau_[j] - h * joint_k_[j] * qd_[j]);
  for (int b = 0; b < nb_; ++b) {
    // Only the bodies with contact terms now or at the last step need their matrix rewritten.
    if (data_.ext_linearised[b]) {
      body_matrix_[b] = model_.chain.spatial_inertia[b] + h * data_.D_ext[b] + (h * h) * data_.K_ext[b];
      body_matrix_modified_[b] = 1;
    } else if (body_matrix_modified_[b]) {
      body_matrix_[b] = model_.chain.spatial_inertia[b];
      body_matrix_modified_[b] = 0;
    }
    armature_[b] = h * joint_c_[b] + h * h * joint_k_[b];
  }
  const bool prescribed = options_.base != BaseDrive::Force;
  double v_next = 0.0;
  if (options_.base == BaseDrive::Speed) {
    double accel = 0.0;
    v_next = speed_command(time_ + h, &accel);
  }
  const double reaction = solve_joint_space(model_.chain, data_, body_matrix_, armature_.data(), rhs_,
                                            prescribed, v_next - qd_[0], dv_, &data_.f, h);
  drive_force_ = prescribed ? reaction / h : tau_[0];
  y_.segment(nb_, nb_) += dv_;
  y_.head(nb_) += h * y_.segment(nb_, nb_);
  // A prescribed insertion is kinematics, not dynamics: the trapezoid rule integrates its speed
  // profile (exact to O(h^4) over the half-cosine ramp, whose acceleration vanishes at both ends).
  if (prescribed) y_[0] = q_[0] + 0.5 * h * (qd_[0] + v_next);
  y_.tail(2 * n_) += h * rk_.k1.tail(2 * n_);

  // The change of the accelerations and temperature rates between this step and the last, per
  // second between their mid-points, for the quiet test; a prescribed insertion is kinematics
  // and left out.
  if (!(options_.quiet_step_s > options_.dt_s)) return m;
  accel_.swap(accel_last_);
  temperature_rate_.swap(temperature_rate_last_);
  accel_ = dv_ / h;
  if (prescribed) accel_[0] = 0.0;
  temperature_rate_ = rk_.k1.tail(2 * n_);
  if (rates_known_ > 0) {
    const double span = 0.5 * (h + h_last_);
    accel_change_ = (accel_ - accel_last_).lpNorm<Eigen::Infinity>() / span;
    temperature_rate_change_ =
        n_ > 0 ? (temperature_rate_ - temperature_rate_last_).lpNorm<Eigen::Infinity>() / span : 0.0;
  }
  rates_known_ = std::min(rates_known_ + 1, 2);
  h_last_ = h;
  return m;
}

void Simulation::update_servo(double dt) {
  if (!servo_on_) return;
  for (int j = 1; j <= n_; ++j) {
    if (!engaged_[static_cast<size_t>(j)]) {
      power1_[j] = power2_[j] = 0.0;
      integral_[j] = 0.0;
      continue;
    }
    const double pmax = model_.sma[j].spring.max_power_W;
    const double e = orders_[j] - y_[j];
    const double u = model_.servo.kp_W_rad * e + model_.servo.ki_W_rad_s * integral_[j];
    const SmaSpringParams& sp = model_.sma[j].spring;
    // Above the cap, at most the power that holds the wire at the cap against convection.
    const double T_cap = sp.A_f_C + model_.servo.overheat_margin_C;
    const double hold = std::max(0.0, sp.convective_conductance_W_K() * (T_cap - sp.ambient_C));
    const double cap1 = temperature_C(j, 1) >= T_cap ? std::min(pmax, hold) : pmax;
    const double cap2 = temperature_C(j, 2) >= T_cap ? std::min(pmax, hold) : pmax;
    power1_[j] = std::clamp(u, 0.0, cap1);
    power2_[j] = std::clamp(-u, 0.0, cap2);
    const bool winding = (u >= cap1 && e > 0.0) || (u <= -cap2 && e < 0.0);
    if (!winding) integral_[j] += e * dt;
  }
}

void Simulation::check_state() {
  const Eigen::Index ny = y_.size();
  for (Eigen::Index i = 0; i < ny; ++i) {
    if (std::isfinite(y_[i])) continue;
    int link = -1;
    const char* what = "temperature";
    if (i < nb_) { link = static_cast<int>(i); what = "position"; }
    else if (i < 2 * nb_) { link = static_cast<int>(i - nb_); what = "velocity"; }
    else if (i < 2 * nb_ + n_) link = static_cast<int>(i - 2 * nb_ + 1);
    else link = static_cast<int>(i - 2 * nb_ - n_ + 1);
    throw SimulationError(time_, link, std::string("non-finite ") + what);
  }
}

int Simulation::advance(long max_steps) {
  double dt = options_.dt_s;
  int taken = 1;
  if (options_.integrator != Integrator::Implicit) update_servo(dt);
  stage_ = 0;
  auto f = [this](double t, const Eigen::VectorXd& y, Eigen::VectorXd& dydt) { derivative(t, y, dydt); };
  if (options_.integrator == Integrator::RK2) {
    rk2_step(f, time_, dt, y_, rk_);
  } else if (options_.integrator == Integrator::RK4) {
    rk4_step(f, time_, dt, y_, rk_);
  } else if (options_.integrator == Integrator::Implicit) {
    taken = implicit_step(static_cast<int>(std::clamp(max_steps, 1L, 1L << 20)));
    dt *= taken;
  } else {
    derivative(time_, y_, rk_.k1, armature_.data());
    y_.segment(nb_, nb_) += dt * rk_.k1.segment(nb_, nb_);
    y_.head(nb_) += dt * y_.segment(nb_, nb_);
    y_.tail(2 * n_) += dt * rk_.k1.tail(2 * n_);
  }

  // Checks on the state at the step's start (recorded by the first stage).
  const double ke_limit = 0.5 * total_mass_ * options_.max_speed_m_s * options_.max_speed_m_s;
  if (!(kinetic_energy_ <= ke_limit)) {
    int worst = 0;
    double e_worst = -1.0;
    for (int b = 0; b < nb_; ++b) {
      const double e = 0.5 * data_.v[b].dot(model_.chain.spatial_inertia[b] * data_.v[b]);
      if (e > e_worst) { e_worst = e; worst = b; }
    }
    char buf[128];
    std::snprintf(buf, sizeof buf, "kinetic energy %.3g J exceeds %.3g J (the chain at %g m/s)",
                  kinetic_energy_, ke_limit, options_.max_speed_m_s);
    throw SimulationError(time_, worst, buf);
  }
  // The duct's wall and the introducer's: a point deeper than the link radius has gone through.
  auto check_depth = [&](double depth_m, int body, const char* format) {
    if (!(options_.grid && depth_m > model_.chain.link_radius_m)) return;
    char buf[128];
    std::snprintf(buf, sizeof buf, format, depth_m * 1e3, model_.chain.link_radius_m * 1e3);
    throw SimulationError(time_, body, buf);
  };
  check_depth(contact_.max_penetration_m, contact_.max_penetration_body,
              "penetration %.3f mm deeper than the link radius %.3f mm");
  check_depth(contact_.introducer_max_penetration_m, contact_.introducer_max_penetration_body,
              "pressed %.3f mm into the introducer's wall, deeper than the link radius %.3f mm");

  if (self_contact_.max_overlap_m > model_.chain.link_radius_m) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "links %d and %d overlap by %.3f mm, more than the link radius %.3f mm",
                  self_contact_.max_overlap_link_i, self_contact_.max_overlap_link_j,
                  self_contact_.max_overlap_m * 1e3, model_.chain.link_radius_m * 1e3);
    throw SimulationError(time_, self_contact_.max_overlap_link_j, buf);
  }

  time_ += dt;
  ++steps_;
  check_state();
  for (int j = 1; j <= n_; ++j) {
    sma_update_phase(model_.sma[j].spring, phase1_[j], temperature_C(j, 1));
    sma_update_phase(model_.sma[j].spring, phase2_[j], temperature_C(j, 2));
    sma_energy_ += (power1_[j] + power2_[j]) * dt;
  }
  if (options_.base == BaseDrive::Speed && !stalled_ &&
      std::abs(drive_force_) > options_.max_insertion_force_N) {
    double a = 0.0;
    v_from_ = speed_command(time_, &a);
    v_to_ = 0.0;
    t_from_ = time_;
    stalled_ = true;
    stall_time_ = time_;
  }
  return taken;
}

}  // namespace endoproto::sim

namespace endoproto::sim {

double stable_time_step(const SimulationModel& model, bool with_contact, Integrator integrator) {
  if (integrator == Integrator::Implicit) return implicit_time_step(model);
  const ChainModel& c = model.chain;
  double dt = 1e-4;
  for (int b = 1; b <= c.n_links; ++b) {
    const double L = c.length_m[b], m = c.mass_kg[b];
    const double I = 0.5 * (c.inertia_com[b](0, 0) + m * 0.25 * L * L);
    const JointParams& j = model.joints[b];
    const double a = model.sma[b].lever_arm_m;
    const double k_sma = 2.0 * a * a * model.sma[b].spring.stiffness_N_m(0.0);
    const double lambda = integrator == Integrator::SemiImplicit ? 0.0 : j.damping_Nms_rad / I;
    const double omega = std::sqrt((j.stiffness_Nm_rad + j.limit_stiffness_Nm_rad + k_sma) / I);
    const double rate = std::max(lambda, omega);
    // RK4 holds |lambda h| <= 2.78 on both axes; symplectic Euler omega h < 2.
    const double bound = integrator == Integrator::SemiImplicit ? 2.0 : 2.78;
    if (rate > 0) dt = std::min(dt, 0.5 * bound / rate);
    if (with_contact) {
      const double n = model.rings_per_link * model.points_per_ring + model.points_per_ring + 1;
      const double wc = std::sqrt(n * model.contact.stiffness_N_m / m) +
                        n * model.contact.damping_Ns_m / m;
      dt = std::min(dt, 0.5 * (integrator == Integrator::SemiImplicit ? 2.0 : 2.78) / wc);
    }
  }
  return dt;
}

}  // namespace endoproto::sim

namespace endoproto::sim {

double implicit_time_step(const SimulationModel&) { return 5e-4; }

double quiet_time_step(const SimulationModel&) { return 5e-3; }

}  // namespace endoproto::sim
