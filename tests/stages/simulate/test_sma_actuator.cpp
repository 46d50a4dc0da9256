// The SMA spring model against its closed forms.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "stages/simulate/sma_actuator.hpp"

using namespace endoproto::sim;

TEST(SmaActuator, FullBranchesAreTheLiangRogersCosineLaw) {
  const SmaSpringParams p;
  SmaPhaseState s = sma_initial_state(p.ambient_C, 1.0);
  for (double T = p.ambient_C; T <= 80.0; T += 0.25) {
    sma_update_phase(p, s, T);
    double expected = 1.0;
    if (T >= p.A_s_C) expected = T >= p.A_f_C ? 0.0 : 0.5 * (std::cos(std::numbers::pi * (T - p.A_s_C) / (p.A_f_C - p.A_s_C)) + 1.0);
    ASSERT_NEAR(s.xi, expected, 1e-12) << "heating, T = " << T;
  }
  for (double T = 80.0; T >= 20.0; T -= 0.25) {
    sma_update_phase(p, s, T);
    double expected = 0.0;
    if (T <= p.M_s_C) expected = T <= p.M_f_C ? 1.0 : 0.5 * (std::cos(std::numbers::pi * (T - p.M_f_C) / (p.M_s_C - p.M_f_C)) + 1.0);
    ASSERT_NEAR(s.xi, expected, 1e-12) << "cooling, T = " << T;
  }
}

TEST(SmaActuator, PartialReversalIsContinuousAndHysteretic) {
  const SmaSpringParams p;
  SmaPhaseState s = sma_initial_state(p.ambient_C, 1.0);
  for (double T = p.ambient_C; T < 57.0; T += 0.1) sma_update_phase(p, s, T);
  sma_update_phase(p, s, 57.0);
  const double xi_top = s.xi;
  ASSERT_GT(xi_top, 0.2);
  ASSERT_LT(xi_top, 0.8);
  // Cooling from mid-transformation: nothing changes until M_s (the hysteresis gap), then xi
  // climbs back continuously to 1 at M_f.
  double previous = xi_top;
  for (double T = 56.9; T >= 20.0; T -= 0.1) {
    sma_update_phase(p, s, T);
    EXPECT_GE(s.xi, previous - 1e-12);
    EXPECT_LE(s.xi - previous, 0.02) << "jump at T = " << T;
    if (T > p.M_s_C) {
      EXPECT_NEAR(s.xi, xi_top, 1e-12);
    }
    previous = s.xi;
  }
  EXPECT_NEAR(s.xi, 1.0, 1e-12);
}

TEST(SmaActuator, HeatBalanceIsFirstOrderWithAnalyticSolution) {
  const SmaSpringParams p;
  const double C = p.heat_capacity_J_K(), G = p.convective_conductance_W_K();
  const double P = 0.1, tau = C / G, T_inf = p.ambient_C + P / G;
  double T = p.ambient_C;
  const double dt = 1e-5;
  for (int i = 0; i < 20000; ++i) {  // 0.2 s, RK2
    const double k1 = sma_temperature_rate(p, T, P);
    const double k2 = sma_temperature_rate(p, T + dt * k1, P);
    T += 0.5 * dt * (k1 + k2);
  }
  const double exact = T_inf + (p.ambient_C - T_inf) * std::exp(-0.2 / tau);
  EXPECT_NEAR(T, exact, 1e-6);
  // Power is clamped: negative is no power, above P_max is P_max.
  EXPECT_DOUBLE_EQ(sma_temperature_rate(p, 50.0, -1.0), sma_temperature_rate(p, 50.0, 0.0));
  EXPECT_DOUBLE_EQ(sma_temperature_rate(p, 50.0, 10.0), sma_temperature_rate(p, 50.0, p.max_power_W));
}

TEST(SmaActuator, SpringLawOfIkuta) {
  const SmaSpringParams p;
  const double d = p.wire_diameter_m, D = p.coil_diameter_m, n = p.active_coils;
  EXPECT_NEAR(p.stiffness_N_m(0.0), p.G_austenite_Pa * std::pow(d, 4) / (8 * std::pow(D, 3) * n), 1e-9);
  EXPECT_NEAR(p.stiffness_N_m(1.0), p.G_martensite_Pa * std::pow(d, 4) / (8 * std::pow(D, 3) * n), 1e-9);
  // Martensite rests at its residual extension; austenite at the memorised length.
  EXPECT_NEAR(sma_force_N(p, 1.0, p.residual_extension_m), 0.0, 1e-15);
  EXPECT_NEAR(sma_force_N(p, 0.0, 0.0), 0.0, 1e-15);
  // Heating a spring held at delta_L raises its tension from zero to k_A delta_L.
  EXPECT_NEAR(sma_force_N(p, 0.0, p.residual_extension_m), p.stiffness_N_m(0.0) * p.residual_extension_m, 1e-15);
  EXPECT_NEAR(p.stiffness_N_m(0.0) / p.stiffness_N_m(1.0), p.G_austenite_Pa / p.G_martensite_Pa, 1e-12);
  EXPECT_NEAR(p.wire_mass_kg(), 6450.0 * std::numbers::pi * 0.25 * d * d * std::numbers::pi * D * n, 1e-18);
}

TEST(SmaActuator, LatentHeatSlowsHeatingThroughTheTransformation) {
  SmaSpringParams p;
  p.latent_heat_J_kg = 24200.0;
  const SmaPhaseState s = sma_initial_state(p.ambient_C, 1.0);
  // The branch slope against a central difference of the fraction itself (truth), 1e-6 1/K.
  for (double T : {52.0, 57.5, 63.0}) {
    const double h = 1e-4;
    const double fd = (sma_martensite_fraction(p, s, T + h) - sma_martensite_fraction(p, s, T - h)) / (2 * h);
    EXPECT_NEAR(sma_martensite_slope(p, s, T), fd, 1e-6) << T;
    // Effective capacity m (c_p + L |xi'|): the rate is the sensible rate scaled down by it.
    const double sensible = sma_temperature_rate(p, T, 0.3);
    const double m = p.wire_mass_kg();
    const double expected = sensible * m * p.specific_heat_J_kgK /
                            (m * (p.specific_heat_J_kgK - p.latent_heat_J_kg * fd));
    EXPECT_NEAR(sma_temperature_rate(p, s, T, 0.3), expected, 1e-6 * std::abs(expected));
  }
  // Outside the transformation range the latent term vanishes.
  EXPECT_EQ(sma_martensite_slope(p, s, 45.0), 0.0);
  EXPECT_DOUBLE_EQ(sma_temperature_rate(p, s, 45.0, 0.3), sma_temperature_rate(p, 45.0, 0.3));
}
