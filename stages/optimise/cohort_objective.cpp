#include "stages/optimise/cohort_objective.hpp"

#include <algorithm>
#include <stdexcept>

namespace endoproto {

namespace {

template <class T>
std::vector<std::unique_ptr<Objective>> as_objectives(std::vector<std::unique_ptr<T>> cases) {
  std::vector<std::unique_ptr<Objective>> out;
  for (auto& c : cases) out.push_back(std::move(c));
  return out;
}

}  // namespace

CohortObjective::CohortObjective(std::vector<std::unique_ptr<Objective>> cases, std::vector<std::string> names,
                                 CohortAggregate aggregate)
    : cases_(std::move(cases)), names_(std::move(names)), aggregate_(aggregate) {
  if (cases_.empty() || cases_.size() != names_.size()) throw std::invalid_argument("cases: expected one name a case");
  per_case_ = 1 + cases_.front()->figure_names().size();
}

CohortLevel1Objective::CohortLevel1Objective(std::vector<std::unique_ptr<Level1Objective>> cases,
                                             std::vector<std::string> names, CohortAggregate aggregate)
    : CohortObjective(as_objectives(std::move(cases)), std::move(names), aggregate) {}

CohortMechanicalObjective::CohortMechanicalObjective(std::vector<std::unique_ptr<MechanicalObjective>> cases,
                                                     std::vector<std::string> names, CohortAggregate aggregate)
    : CohortObjective(as_objectives(std::move(cases)), std::move(names), aggregate) {}

std::vector<std::string> CohortObjective::figure_names() const {
  std::vector<std::string> out;
  for (std::size_t c = 0; c < cases_.size(); ++c) {
    out.push_back(names_[c] + ".f");
    for (const std::string& n : cases_[c]->figure_names()) out.push_back(names_[c] + "." + n);
  }
  return out;
}

void CohortObjective::prepare_workers(int workers) {
  for (auto& o : cases_) o->prepare_workers(workers);
}

double CohortLevel1Objective::case_score(const Level1Objective& o, double f) {
  return f / static_cast<double>(o.follower().trajectory().target_index);
}

double CohortObjective::combine(const std::vector<double>& fitness, CohortAggregate aggregate) {
  if (aggregate == CohortAggregate::Worst) return *std::min_element(fitness.begin(), fitness.end());
  double sum = 0.0;
  for (double f : fitness) sum += f;  // in case order: the same sum for any evaluator
  return sum / static_cast<double>(fitness.size());
}

Evaluation CohortObjective::evaluate_unit(const Genome& genome, int unit, const EvaluationContext& context) const {
  // The objectives of every level draw nothing from the stream; each case still gets the
  // design's own stream.
  const Evaluation e = cases_[static_cast<std::size_t>(unit)]->evaluate(genome, context);
  Evaluation out;
  out.fitness = score(unit, e.fitness);
  out.figures.reserve(per_case_);
  out.figures.push_back(e.fitness);
  out.figures.insert(out.figures.end(), e.figures.begin(), e.figures.end());
  return out;
}

Evaluation CohortObjective::combine_units(std::vector<Evaluation> units) const {
  Evaluation out;
  out.figures.reserve(per_case_ * units.size());
  std::vector<double> score;
  for (const Evaluation& u : units) {
    score.push_back(u.fitness);
    out.figures.insert(out.figures.end(), u.figures.begin(), u.figures.end());
  }
  out.fitness = combine(score, aggregate_);
  return out;
}

Evaluation CohortObjective::evaluate(const Genome& genome, const EvaluationContext& context) const {
  std::vector<Evaluation> units;
  for (int c = 0; c < case_count(); ++c) units.push_back(evaluate_unit(genome, c, context));
  return combine_units(std::move(units));
}

Evaluation CohortObjective::case_evaluation(const Evaluation& cohort, int c) const {
  const auto first = cohort.figures.begin() + static_cast<std::ptrdiff_t>(per_case_ * c);
  Evaluation e;
  e.fitness = *first;
  e.figures.assign(first + 1, first + static_cast<std::ptrdiff_t>(per_case_));
  return e;
}

}  // namespace endoproto
