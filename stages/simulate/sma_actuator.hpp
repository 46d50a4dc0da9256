// Behavioural model of one shape-memory-alloy (NiTi) coil spring, after Liang & Rogers (1990)
// for the phase kinetics and Ikuta et al. (1988) for the spring law.
//
//   heat balance   m_w c_p dT/dt = P - h A_w (T - T_amb) + m_w L_h dxi/dt,   P in [0, P_max]
//                  (cooling is passive; L_h the latent heat, absorbed as martensite turns into
//                  austenite on heating and released on cooling: with dxi/dt = xi'(T) dT/dt it
//                  is an effective heat capacity m_w (c_p + L_h |xi'(T)|) along the branch)
//   phase          martensite fraction xi in [0, 1], a hysteretic function of T:
//                    heating (A_s..A_f):  xi = xi_r * g_A(T) / g_A(T_r),
//                                         g_A(T) = (1 + cos(pi (T - A_s) / (A_f - A_s))) / 2
//                    cooling (M_s..M_f):  1 - xi = (1 - xi_r) * g_M(T) / g_M(T_r),
//                                         g_M(T) = (1 - cos(pi (T - M_f) / (M_s - M_f))) / 2
//                  with (T_r, xi_r) the point where the current branch started. This is the
//                  cosine law of Liang-Rogers made continuous at partial reversals (a full
//                  branch from xi = 1 or 0 is exactly the cosine law).
//   spring         k(xi) = G(xi) d^4 / (8 D^3 n),  G(xi) = G_A + xi (G_M - G_A)
//                  F = k(xi) (delta - xi delta_L): martensite rests at the residual extension
//                  delta_L, austenite returns to its memorised length (delta = 0).
//
// SI units: m, kg, s, N, W, degrees Celsius for temperatures.
#pragma once

namespace endoproto::sim {

struct SmaSpringParams {
  double wire_diameter_m = 0.15e-3;
  double coil_diameter_m = 1.0e-3;
  double active_coils = 10.0;
  double G_austenite_Pa = 25e9;
  double G_martensite_Pa = 7.5e9;
  double residual_extension_m = 1.0e-3;  // delta_L
  double M_f_C = 30.0, M_s_C = 40.0, A_s_C = 50.0, A_f_C = 65.0;
  double density_kg_m3 = 6450.0;
  double specific_heat_J_kgK = 837.0;
  double latent_heat_J_kg = 0.0;  // L_h; 0 drops the term
  double convection_W_m2K = 400.0;
  double ambient_C = 37.0;
  double max_power_W = 0.5;

  double wire_length_m() const;   // pi D n
  double wire_mass_kg() const;
  double wire_area_m2() const;    // lateral surface pi d l
  double heat_capacity_J_K() const { return wire_mass_kg() * specific_heat_J_kgK; }
  double convective_conductance_W_K() const { return convection_W_m2K * wire_area_m2(); }
  double stiffness_N_m(double xi) const;
};

// Hysteresis memory of one spring, updated once per accepted time step.
struct SmaPhaseState {
  double xi = 1.0;           // current martensite fraction
  double branch_T_C = 37.0;  // T_r: temperature where the current branch began
  double branch_xi = 1.0;    // xi_r
  double last_T_C = 37.0;    // temperature at the last update
  int direction = 0;         // +1 heating, -1 cooling, 0 not yet moving
};

// A spring in equilibrium at T (fully martensitic when T is below A_s after cooling from above).
SmaPhaseState sma_initial_state(double T_C, double xi);

// Martensite fraction at temperature T reached from `state` (no update of the memory).
double sma_martensite_fraction(const SmaSpringParams& p, const SmaPhaseState& state, double T_C);

// Advances the memory to temperature T (starting a new branch when the direction reverses).
void sma_update_phase(const SmaSpringParams& p, SmaPhaseState& state, double T_C);

// dT/dt for power P (clamped to [0, P_max]), without the latent heat.
double sma_temperature_rate(const SmaSpringParams& p, double T_C, double power_W);

// d xi / dT (1/K, <= 0) of the branch that `state` would follow to temperature T.
double sma_martensite_slope(const SmaSpringParams& p, const SmaPhaseState& state, double T_C);

// dT/dt with the latent heat of the transformation along the branch of `state`.
double sma_temperature_rate(const SmaSpringParams& p, const SmaPhaseState& state, double T_C,
                            double power_W);

// Spring tension for extension delta (m) beyond the memorised length, at fraction xi.
double sma_force_N(const SmaSpringParams& p, double xi, double extension_m);

}  // namespace endoproto::sim
