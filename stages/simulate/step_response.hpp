// The paper's Figure 4 experiment (Dumont, Kuhl, Bidaud, ISR 2002, section 2.3.3): the base is
// held, there is no duct and no gravity (the paper's figure shows the controller alone, and a
// horizontal chain under gravity would not hold a 10 degree pose with every joint ordered the
// same), and every joint is ordered the same angle at t = 0; the joint servos heat the SMA
// springs and the chain curls.
//
// Measures per joint j = 1..N (base first):
//   response_time_s   last entry into the band |theta - order| <= band * |order| (the time from
//                     which the joint stays in the band to the end of the run); NaN if it is out
//                     of the band at the end
//   steady_error_deg  largest |theta - order| over the final `steady_window_s` of the run
//   overshoot_deg     largest theta - order over the run (0 when it never passes the order)
//   rms_deviation_deg RMS of theta - order from `oscillation_from_s` to the end: how much the
//                     joint still oscillates once the head has answered
#pragma once

#include <vector>

#include "formats/trajectory.hpp"
#include "stages/simulate/simulator.hpp"

namespace endoproto::sim {

struct StepOrderOptions {
  double order_deg = 10.0;
  double duration_s = 3.0;
  double dt_s = 1e-4;
  Integrator integrator = Integrator::RK4;
  double band = 0.05;
  double steady_window_s = 0.5;
  double oscillation_from_s = 0.5;
  double sample_period_s = 1e-3;  // trajectory and metric sampling
};

struct StepOrderResult {
  std::vector<double> response_time_s;    // N
  std::vector<double> steady_error_deg;   // N
  std::vector<double> overshoot_deg;      // N
  std::vector<double> rms_deviation_deg;  // N
  double sma_energy_J = 0.0;
  long steps = 0;
  double simulated_time_s = 0.0;
  ChainTrajectory trajectory;             // sampled every sample_period_s
};

StepOrderResult run_step_order(const SimulationModel& model, const StepOrderOptions& options);

// The metrics above from a sampled trajectory (angles in degrees).
void step_order_metrics(const ChainTrajectory& t, const StepOrderOptions& options, StepOrderResult& r);

}  // namespace endoproto::sim
