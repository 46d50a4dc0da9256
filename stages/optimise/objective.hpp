// What the genetic algorithm optimises: an Objective turns a genome into a fitness (to maximise)
// and a few named figures that the history and the report carry.
//
// Level 1 (geometric, stages/optimise/level1_objective.hpp) decodes link lengths and follows a
// trajectory kinematically. Levels 2 and 3 are further Objectives: they decode real genes into
// the actuator and joint fields of a ChainDesign whose lengths come from level 1, and run the
// simulate library in-process; the engine does not change.
#pragma once

#include <string>
#include <vector>

#include "stages/optimise/genome.hpp"
#include "stages/optimise/random_stream.hpp"

namespace endoproto {

struct Evaluation {
  double fitness = 0.0;         // larger is better; must be finite
  std::vector<double> figures;  // one per Objective::figure_names()
};

// Passed to every evaluation.
struct EvaluationContext {
  RandomStream* rng = nullptr;  // the individual's own stream (seed, generation, index)
  int worker = 0;               // in [0, workers given to prepare_workers): selects a workspace
};

class Objective {
 public:
  virtual ~Objective() = default;

  virtual const GenomeLayout& layout() const = 0;
  virtual std::vector<std::string> figure_names() const = 0;

  // Called once before a run with the number of workers that will call evaluate concurrently,
  // so that an objective can allocate one workspace per worker (a simulation state) up front.
  virtual void prepare_workers(int /*workers*/) {}

  // Thread-safe for distinct context.worker values. Deterministic given the genome and the
  // context's stream.
  virtual Evaluation evaluate(const Genome& genome, const EvaluationContext& context) const = 0;

  // An evaluation may split into units of work (a cohort: one design on one case), which a run
  // spreads over threads and ranks as it does whole evaluations; combine_units forms the
  // design's evaluation from its units', given in unit order, so the result does not depend on
  // who evaluated what. Default: one unit, the evaluation itself.
  virtual int units() const { return 1; }
  virtual Evaluation evaluate_unit(const Genome& genome, int /*unit*/, const EvaluationContext& context) const {
    return evaluate(genome, context);
  }
  virtual Evaluation combine_units(std::vector<Evaluation> units) const { return std::move(units.front()); }

  // Distance between two genomes as the objective sees them, in [0, 1], for the population's
  // diversity. Default: genome_distance over all genes.
  virtual double distance(const Genome& a, const Genome& b) const { return genome_distance(layout(), a, b); }
};

}  // namespace endoproto
