#include "stages/optimise/mechanical_population.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <sstream>

#include "formats/error.hpp"
#include "stages/optimise/level1_objective.hpp"

namespace endoproto {

namespace {

// The lengths of a level-1 population's individuals, best first, decoded with the file's layout.
std::vector<std::vector<double>> level1_lengths(const OptimiseInit& init, const Trajectory& trajectory) {
  const std::string where = init.path.string();
  if (init.length_bits != kLevel1LengthBits)
    fail(where, "layout.length_bits",
         "is " + std::to_string(init.length_bits) + ", level 1 writes " + std::to_string(kLevel1LengthBits));
  Level1Settings s;
  s.max_links = init.max_links;
  s.min_length_mm = init.min_length_mm;
  s.length_step_mm = init.length_step_mm;
  s.follow.joint_limit_deg = init.base_design.joints.limit_deg;
  std::optional<Level1Objective> decoder;
  try {
    decoder.emplace(trajectory, s);
  } catch (const std::invalid_argument& e) {
    fail(where, "layout", e.what());
  }
  std::vector<std::vector<double>> out;
  for (std::size_t i = 0; i < init.genomes.size(); ++i) {
    validate_genome(decoder->layout(), init.genomes[i], where + ": individuals[" + std::to_string(i) + "]");
    out.push_back(decoder->decode(init.genomes[i]));
  }
  return out;
}

void check_real_layout(const OptimiseInit& init) {
  const std::string where = init.path.string();
  const std::vector<RealGeneSpec>& expected = mechanical_real_genes();
  if (init.real_genes.size() != expected.size())
    fail(where, "layout.reals",
         std::to_string(init.real_genes.size()) + " genes, the run expects " + std::to_string(expected.size()) +
             ": inconsistent --init");
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const RealGeneSpec& a = init.real_genes[i];
    const RealGeneSpec& b = expected[i];
    if (a.name != b.name || a.unit != b.unit || std::abs(a.min - b.min) > 1e-12 || std::abs(a.max - b.max) > 1e-12) {
      std::ostringstream s;
      s << "is " << a.name << " [" << a.min << ", " << a.max << "] " << a.unit << ", the run expects " << b.name << " ["
        << b.min << ", " << b.max << "] " << b.unit << ": inconsistent --init";
      fail(where, "layout.reals[" + std::to_string(i) + "]", s.str());
    }
  }
}

}  // namespace

MechanicalStart mechanical_start(const OptimiseInit& init, int level, const Trajectory& trajectory, int population,
                                 std::uint64_t seed) {
  if (init.path.empty())
    fail("--init", "value",
         level == 2 ? "level 2 starts from level 1's last generation: give the population level 1's --population-out "
                      "wrote, or a design"
                    : "level 3 starts from level 2's last generation: give the population level 2's --population-out "
                      "wrote, or a design");
  const std::string where = init.path.string();
  const std::string base_path = init.is_population ? "base_design." : "";
  MechanicalStart st;
  st.base = init.base_design;
  std::vector<Genome> carried;
  if (!init.is_population) {
    st.table = distinct_lengths({init.design_lengths_mm}, where);
  } else if (init.level == 1) {
    if (level == 3)
      fail(where, "level",
           "a level-1 population cannot start level 3, which starts from level 2's parameters: run level 2 on it "
           "first (inconsistent --init)");
    st.table = distinct_lengths(level1_lengths(init, trajectory), where);
  } else {
    if (level == 2 && init.level == 3)
      fail(where, "level", "a level-3 population cannot start level 2: inconsistent --init");
    check_real_layout(init);
    st.table = distinct_lengths(init.lengths_table, where + ": layout");
    if (st.table.size() != static_cast<int>(init.lengths_table.size()))
      fail(where, "layout.lengths_table", "holds the same chain twice");
    const GenomeLayout layout = mechanical_layout(st.table.size());
    for (std::size_t i = 0; i < init.genomes.size(); ++i)
      validate_genome(layout, init.genomes[i], where + ": individuals[" + std::to_string(i) + "]");
    carried = init.genomes;
  }
  // Every chain of the table must make a valid design before the first evaluation.
  for (int i = 0; i < st.table.size(); ++i) {
    ChainDesign d = st.base;
    d.links.lengths_mm = st.table.lengths_mm[static_cast<std::size_t>(i)];
    validate_chain_design(d, where + ": layout.lengths_table[" + std::to_string(i) + "]");
  }
  // The parameters' JSON paths inside the file, for the error naming one out of range.
  st.reference = encode_mechanical(st.base, 0, st.table.size(), where + (base_path.empty() ? "" : ": base_design"));

  const std::size_t n = static_cast<std::size_t>(population);
  if (!init.is_population) {
    st.initial = {st.reference};
  } else if (init.level == 1) {
    const GenomeLayout layout = mechanical_layout(st.table.size());
    st.initial.push_back(st.reference);
    for (std::size_t s = 1; s < n && s < static_cast<std::size_t>(st.table.size()); ++s) {
      RandomStream rng(seed, 0, s, StreamPurpose::Initialise);
      Genome g = random_genome(layout, rng);
      g.integers[0] = static_cast<long>(s);
      st.initial.push_back(std::move(g));
    }
  } else {
    for (std::size_t i = 0; i < carried.size() && st.initial.size() + 1 < n; ++i) st.initial.push_back(carried[i]);
    st.initial.push_back(st.reference);
  }
  return st;
}

std::string mechanical_population_json_text(const MechanicalObjective& objective,
                                            const std::vector<Individual>& population, int generation,
                                            std::uint64_t seed) {
  using ordered_json = nlohmann::ordered_json;
  ordered_json j;
  j["format"] = "endoproto-ga-population";
  j["version"] = 1;
  j["level"] = objective.settings().level;
  j["generation"] = generation;
  j["seed"] = seed;
  ordered_json reals = ordered_json::array();
  for (const RealGeneSpec& g : objective.layout().reals)
    reals.push_back({{"name", g.name}, {"unit", g.unit}, {"min", g.min}, {"max", g.max}});
  j["layout"] = {{"lengths_table", objective.table().lengths_mm}, {"reals", reals}};
  j["base_design"] = ordered_json::parse(to_json_text(objective.base_design()));
  ordered_json individuals = ordered_json::array();
  for (const Individual& ind : population) {
    const std::vector<double>& lengths =
        objective.table().lengths_mm.at(static_cast<std::size_t>(ind.genome.integers.at(0)));
    individuals.push_back({{"f", ind.evaluation.fitness},
                           {"n_links", lengths.size()},
                           {"link_lengths_mm", lengths},
                           {"genome", {{"bits", ""}, {"integers", ind.genome.integers}, {"reals", ind.genome.reals}}}});
  }
  j["individuals"] = std::move(individuals);
  return j.dump(1) + "\n";
}

}  // namespace endoproto
