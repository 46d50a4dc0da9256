#include "stages/simulate/sma_actuator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace endoproto::sim {

double SmaSpringParams::wire_length_m() const { return std::numbers::pi * coil_diameter_m * active_coils; }

double SmaSpringParams::wire_mass_kg() const {
  return density_kg_m3 * std::numbers::pi * 0.25 * wire_diameter_m * wire_diameter_m * wire_length_m();
}

double SmaSpringParams::wire_area_m2() const { return std::numbers::pi * wire_diameter_m * wire_length_m(); }

double SmaSpringParams::stiffness_N_m(double xi) const {
  const double G = G_austenite_Pa + xi * (G_martensite_Pa - G_austenite_Pa);
  const double d2 = wire_diameter_m * wire_diameter_m;
  return G * d2 * d2 / (8.0 * coil_diameter_m * coil_diameter_m * coil_diameter_m * active_coils);
}

static double g_heating(const SmaSpringParams& p, double T) {
  const double t = std::clamp((T - p.A_s_C) / (p.A_f_C - p.A_s_C), 0.0, 1.0);
  return 0.5 * (1.0 + std::cos(std::numbers::pi * t));  // 1 below A_s, 0 above A_f
}

static double g_cooling(const SmaSpringParams& p, double T) {
  const double t = std::clamp((T - p.M_f_C) / (p.M_s_C - p.M_f_C), 0.0, 1.0);
  return 0.5 * (1.0 - std::cos(std::numbers::pi * t));  // 1 above M_s, 0 below M_f
}

double sma_martensite_fraction(const SmaSpringParams& p, const SmaPhaseState& s, double T) {
  if (T > s.branch_T_C) {  // heating branch from (T_r, xi_r)
    const double g0 = g_heating(p, s.branch_T_C);
    if (g0 <= 0.0) return s.branch_xi;  // already above A_f: nothing left to transform
    return std::clamp(s.branch_xi * g_heating(p, T) / g0, 0.0, 1.0);
  }
  if (T < s.branch_T_C) {  // cooling branch
    const double g0 = g_cooling(p, s.branch_T_C);
    if (g0 <= 0.0) return s.branch_xi;
    return std::clamp(1.0 - (1.0 - s.branch_xi) * g_cooling(p, T) / g0, 0.0, 1.0);
  }
  return s.branch_xi;
}

SmaPhaseState sma_initial_state(double T_C, double xi) {
  SmaPhaseState s;
  s.xi = s.branch_xi = xi;
  s.branch_T_C = s.last_T_C = T_C;
  return s;
}

void sma_update_phase(const SmaSpringParams& p, SmaPhaseState& s, double T) {
  const int dir = T > s.last_T_C ? 1 : (T < s.last_T_C ? -1 : 0);
  if (dir == 0) return;
  if (dir != s.direction) {
    // A reversal starts a new branch at the current point, which keeps xi continuous.
    s.branch_xi = s.xi;
    s.branch_T_C = s.last_T_C;
    s.direction = dir;
  }
  s.xi = sma_martensite_fraction(p, s, T);
  s.last_T_C = T;
}

double sma_temperature_rate(const SmaSpringParams& p, double T, double power_W) {
  const double P = std::clamp(power_W, 0.0, p.max_power_W);
  return (P - p.convective_conductance_W_K() * (T - p.ambient_C)) / p.heat_capacity_J_K();
}

double sma_martensite_slope(const SmaSpringParams& p, const SmaPhaseState& s, double T) {
  if (T > s.branch_T_C) {
    const double g0 = g_heating(p, s.branch_T_C);
    if (g0 <= 0.0 || T <= p.A_s_C || T >= p.A_f_C) return 0.0;
    const double w = std::numbers::pi / (p.A_f_C - p.A_s_C);
    return -s.branch_xi * 0.5 * w * std::sin(w * (T - p.A_s_C)) / g0;
  }
  if (T < s.branch_T_C) {
    const double g0 = g_cooling(p, s.branch_T_C);
    if (g0 <= 0.0 || T <= p.M_f_C || T >= p.M_s_C) return 0.0;
    const double w = std::numbers::pi / (p.M_s_C - p.M_f_C);
    return -(1.0 - s.branch_xi) * 0.5 * w * std::sin(w * (T - p.M_f_C)) / g0;
  }
  return 0.0;
}

double sma_temperature_rate(const SmaSpringParams& p, const SmaPhaseState& s, double T,
                            double power_W) {
  const double P = std::clamp(power_W, 0.0, p.max_power_W);
  // An unpowered wire at ambient stays there (the general form gives the same 0): the passive
  // chain's springs, every step.
  if (P == 0.0 && T == p.ambient_C) return 0.0;
  const double m = p.wire_mass_kg();
  const double C = m * (p.specific_heat_J_kgK - p.latent_heat_J_kg * sma_martensite_slope(p, s, T));
  return (P - p.convective_conductance_W_K() * (T - p.ambient_C)) / C;
}

double sma_force_N(const SmaSpringParams& p, double xi, double extension_m) {
  return p.stiffness_N_m(xi) * (extension_m - xi * p.residual_extension_m);
}

}  // namespace endoproto::sim
