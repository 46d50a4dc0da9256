// One design scored over a cohort of cases (stages/optimise/cohort_cases.hpp): the objective of
// endoproto-optimise --cases. Each case has its own objective of the level (its trajectory, and
// at level 3 its grid and motion; the same settings, hence the same genome layout); a design's
// fitness is the mean or the worst of the cases' scores, formed in case order, so it is the same
// whichever thread or rank evaluates. Figures: per case, in case order, the case's own fitness
// then its objective's figures.
//   level 1     a case's score is its f over its target's index, good * (i / target_index) *
//               exp(-k dist), in [0, 3]: f itself grows with the count of trajectory points to
//               the target (i), so that the worst f would be the shortest duct's, whatever the
//               design does in the others;
//   levels 2, 3 a case's score is its f = 1 / (1 + J) (mechanical_objective.hpp), in (0, 1],
//               already comparable between ducts (J weighs the reach as a fraction of the
//               target's arc).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "stages/optimise/cohort_cases.hpp"
#include "stages/optimise/level1_objective.hpp"
#include "stages/optimise/mechanical_objective.hpp"

namespace endoproto {

class CohortObjective : public Objective {
 public:
  // `cases` and `names` in case order, at least one, of one layout. Throws std::invalid_argument.
  CohortObjective(std::vector<std::unique_ptr<Objective>> cases, std::vector<std::string> names,
                  CohortAggregate aggregate);

  const GenomeLayout& layout() const override { return cases_.front()->layout(); }
  std::vector<std::string> figure_names() const override;
  void prepare_workers(int workers) override;
  Evaluation evaluate(const Genome& genome, const EvaluationContext& context) const override;
  // A unit is the design on one case: fitness its score, figures the case's fitness and figures.
  int units() const override { return case_count(); }
  Evaluation evaluate_unit(const Genome& genome, int unit, const EvaluationContext& context) const override;
  Evaluation combine_units(std::vector<Evaluation> units) const override;
  // The phenotype distance depends on the settings alone, not on the case: case 0's.
  double distance(const Genome& a, const Genome& b) const override { return cases_.front()->distance(a, b); }

  int case_count() const { return static_cast<int>(cases_.size()); }
  const std::string& case_name(int c) const { return names_[c]; }
  CohortAggregate aggregate() const { return aggregate_; }
  // Case c's own evaluation, taken out of a cohort evaluation's figures.
  Evaluation case_evaluation(const Evaluation& cohort, int c) const;
  // Mean or worst of per-case scores, in case order.
  static double combine(const std::vector<double>& fitness, CohortAggregate aggregate);

 protected:
  const Objective& case_base(int c) const { return *cases_[static_cast<std::size_t>(c)]; }
  // A case's score from its own fitness (default: the fitness itself).
  virtual double score(int /*c*/, double fitness) const { return fitness; }

 private:
  std::vector<std::unique_ptr<Objective>> cases_;
  std::vector<std::string> names_;
  CohortAggregate aggregate_;
  std::size_t per_case_ = 0;  // figures per case: 1 + the case objective's
};

class CohortLevel1Objective final : public CohortObjective {
 public:
  CohortLevel1Objective(std::vector<std::unique_ptr<Level1Objective>> cases, std::vector<std::string> names,
                        CohortAggregate aggregate);
  const Level1Objective& case_objective(int c) const { return static_cast<const Level1Objective&>(case_base(c)); }
  // f / target_index: a case's score, comparable between ducts.
  static double case_score(const Level1Objective& o, double f);

 protected:
  double score(int c, double f) const override { return case_score(case_objective(c), f); }
};

class CohortMechanicalObjective final : public CohortObjective {
 public:
  // Each case's objective on its own task, every one from the same base design, lengths table
  // and settings.
  CohortMechanicalObjective(std::vector<std::unique_ptr<MechanicalObjective>> cases, std::vector<std::string> names,
                            CohortAggregate aggregate);
  const MechanicalObjective& case_objective(int c) const {
    return static_cast<const MechanicalObjective&>(case_base(c));
  }
};

}  // namespace endoproto
