#include "stages/optimise/mechanical_objective.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include "stages/simulate/model_from_design.hpp"
#include "stages/simulate/simulator.hpp"
#include "stages/simulate/step_response.hpp"

namespace endoproto {

std::vector<double> MechanicalFigures::pack() const {
  std::vector<double> v;
#define ENDOPROTO_FIGURE_PACK(name) v.push_back(name);
  ENDOPROTO_MECHANICAL_FIGURES(ENDOPROTO_FIGURE_PACK)
#undef ENDOPROTO_FIGURE_PACK
  return v;
}

MechanicalFigures MechanicalFigures::unpack(const std::vector<double>& v) {
  MechanicalFigures f;
  std::size_t i = 0;
#define ENDOPROTO_FIGURE_UNPACK(name) f.name = v.at(i++);
  ENDOPROTO_MECHANICAL_FIGURES(ENDOPROTO_FIGURE_UNPACK)
#undef ENDOPROTO_FIGURE_UNPACK
  return f;
}

std::vector<std::string> MechanicalFigures::names() {
  return {
#define ENDOPROTO_FIGURE_NAME(name) #name,
      ENDOPROTO_MECHANICAL_FIGURES(ENDOPROTO_FIGURE_NAME)
#undef ENDOPROTO_FIGURE_NAME
  };
}

namespace {

void check_term(const CostTerm& t, const char* name) {
  if (!(std::isfinite(t.weight) && t.weight >= 0.0))
    throw std::invalid_argument(std::string("weights.") + name + ".weight: must be finite and >= 0");
  if (!(std::isfinite(t.scale) && t.scale > 0.0))
    throw std::invalid_argument(std::string("weights.") + name + ".scale: must be finite and > 0");
}

double term(const CostTerm& t, double value) { return t.weight * value / t.scale; }

void copy_run(const DuctRunMeasures& m, MechanicalFigures& f) {
  const sim::DuctRunResult& r = m.run;
  f.max_distance_mm = m.max_distance_mm;
  f.mean_distance_mm = m.mean_distance_mm;
  f.rms_distance_mm = m.rms_distance_mm;
  f.reached_index = m.reached_index;
  f.reach_fraction = m.reach_fraction;
  f.dt_s = m.dt_s;
  f.simulated_time_s = r.simulated_time_s;
  f.steps = double(r.steps);
  f.reached_depth_mm = r.reached_depth_mm;
  f.reached_target = r.reached_target ? 1.0 : 0.0;
  if (r.time_to_target_s) f.time_to_target_s = *r.time_to_target_s;
  f.stalled = r.stalled ? 1.0 : 0.0;
  if (r.stalled) f.stall_time_s = r.stall_time_s;
  f.max_contact_force_N = r.max_contact_force_N;
  f.mean_contact_force_N = r.mean_contact_force_N;
  f.contact_impulse_Ns = r.contact_impulse_Ns;
  f.max_penetration_mm = r.max_penetration_mm;
  f.max_self_overlap_mm = r.max_self_overlap_mm;
  f.max_centreline_deviation_mm = r.max_centreline_deviation_mm;
  f.sma_energy_J = r.sma_energy_J;
}

}  // namespace

MechanicalSettings default_mechanical_settings(int level) {
  MechanicalSettings s;
  s.level = level;
  s.duct.integrator = level == 3 ? sim::Integrator::Implicit : sim::Integrator::SemiImplicit;
  return s;
}

MechanicalObjective::MechanicalObjective(ChainDesign base, LengthsTable table, const MechanicalTask& task,
                                         const MechanicalSettings& s)
    : base_(std::move(base)), table_(std::move(table)), task_(task), settings_(s),
      layout_(mechanical_layout(table_.size())) {
  if (s.level != 2 && s.level != 3) throw std::invalid_argument("level: mechanical levels are 2 and 3");
  if (table_.size() < 1) throw std::invalid_argument("lengths: the table is empty");
  if (s.level == 3 && task.grid() == nullptr) throw std::invalid_argument("grid: level 3 simulates contact, it needs a grid");
  if (!(std::isfinite(s.step_order_deg) && s.step_order_deg != 0.0 && std::abs(s.step_order_deg) < 180.0))
    throw std::invalid_argument("step_order_deg: must be finite, non-zero and within 180 degrees");
  if (!(std::isfinite(s.step_duration_s) && s.step_duration_s > 0.5))
    throw std::invalid_argument("step_duration_s: must exceed the 0.5 s steady window");
  if (!(std::isfinite(s.duct.settle_s) && s.duct.settle_s >= 0.0))
    throw std::invalid_argument("settle_s: must be finite and >= 0");
  if (!(std::isfinite(s.duct.sample_period_s) && s.duct.sample_period_s > 0.0))
    throw std::invalid_argument("sample_period_s: must be finite and > 0");
  if (!(std::isfinite(s.diverged_cost) && s.diverged_cost > 0.0))
    throw std::invalid_argument("diverged_cost: must be finite and > 0");
  const MechanicalWeights& w = s.weights;
  check_term(w.tracking, "tracking");
  check_term(w.response, "response");
  check_term(w.overshoot, "overshoot");
  check_term(w.energy2, "energy2");
  check_term(w.reach, "reach");
  check_term(w.mean_force, "mean_force");
  check_term(w.max_force, "max_force");
  check_term(w.energy3, "energy3");
  if (!(base_.base.insertion_speed_mm_per_s > 0.0))
    throw std::invalid_argument("base.insertion_speed_mm_per_s: the mechanical levels push the chain in (must be > 0)");
  if (base_.controller.type == ControllerType::Passive)
    throw std::invalid_argument("controller.type: the mechanical levels tune a controlled chain (follow or agents)");
  if (s.level == 2 && base_.controller.type != ControllerType::Follow)
    throw std::invalid_argument("controller.type: level 2 follows the trajectory without contact (follow)");
}

MechanicalFigures MechanicalObjective::evaluate_design(const ChainDesign& design) const {
  const MechanicalSettings& s = settings_;
  const MechanicalWeights& w = s.weights;
  const auto t0 = std::chrono::steady_clock::now();
  MechanicalFigures f;
  f.n_links = design.link_count();
  f.total_length_mm = chain_length_mm(design);
  f.target_index = task_.trajectory().target_index;
  f.diverged = 0.0;
  try {
    if (s.level == 2) {
      const sim::SimulationModel model = sim::model_from_design(design, "design");
      sim::StepOrderOptions so;
      so.order_deg = s.step_order_deg;
      so.duration_s = s.step_duration_s;
      so.integrator = s.duct.integrator;
      so.dt_s = sim::stable_time_step(model, false, so.integrator);
      const sim::StepOrderResult step = sim::run_step_order(model, so);
      double response = 0.0, overshoot = 0.0, steady = 0.0;
      for (std::size_t j = 0; j < step.response_time_s.size(); ++j) {
        const double t = step.response_time_s[j];
        response = std::max(response, std::isfinite(t) ? t : so.duration_s);
        overshoot = std::max(overshoot, step.overshoot_deg[j]);
        steady = std::max(steady, step.steady_error_deg[j]);
      }
      f.step_dt_s = so.dt_s;
      f.step_response_time_s = response;
      f.step_overshoot_deg = overshoot;
      f.step_steady_error_deg = steady;
      f.step_energy_J = step.sma_energy_J;
      const DuctRunMeasures m = task_.run(design, false, s.duct);
      copy_run(m, f);
      f.term_tracking = term(w.tracking, m.rms_distance_mm);
      f.term_response = term(w.response, response);
      f.term_overshoot = term(w.overshoot, overshoot);
      f.term_energy = term(w.energy2, step.sma_energy_J + m.run.sma_energy_J);
      f.cost = f.term_tracking + f.term_response + f.term_overshoot + f.term_energy;
    } else {
      const DuctRunMeasures m = task_.run(design, true, s.duct);
      copy_run(m, f);
      f.term_reach = term(w.reach, 1.0 - m.reach_fraction);
      f.term_mean_force = term(w.mean_force, m.run.mean_contact_force_N);
      f.term_max_force = term(w.max_force, m.run.max_contact_force_N);
      f.term_energy = term(w.energy3, m.run.sma_energy_J);
      f.cost = f.term_reach + f.term_mean_force + f.term_max_force + f.term_energy;
    }
  } catch (const sim::SimulationError& e) {
    // A design the simulator cannot carry through is the worst kind, not a reason to stop.
    const MechanicalFigures fresh;
    const double n = f.n_links, length = f.total_length_mm, target = f.target_index;
    f = fresh;
    f.n_links = n;
    f.total_length_mm = length;
    f.target_index = target;
    f.diverged = 1.0;
    f.cost = s.diverged_cost;
    f.divergence = e.what();
  }
  f.eval_wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return f;
}

Evaluation MechanicalObjective::evaluate(const Genome& genome, const EvaluationContext&) const {
  const MechanicalFigures f = evaluate_design(decode(genome));
  Evaluation e;
  e.fitness = fitness_from_cost(f.cost);
  e.figures = f.pack();
  return e;
}

}  // namespace endoproto
