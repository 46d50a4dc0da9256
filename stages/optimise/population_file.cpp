#include "stages/optimise/population_file.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>

#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto {

namespace {

using json = nlohmann::json;
using ordered_json = nlohmann::ordered_json;

constexpr const char* kPopulationFormat = "endoproto-ga-population";
constexpr const char* kDesignFormat = "endoproto-chain-design";
constexpr std::int64_t kMaxInitBytes = std::int64_t{64} << 20;
// A population file holds at most this many individuals: far above any useful population, far
// below what could exhaust memory.
constexpr std::size_t kMaxIndividuals = 100000;

const json& member(const json& object, const char* key, const std::string& where, const std::string& path) {
  const auto it = object.find(key);
  if (it == object.end()) fail(where, path.empty() ? key : path + "." + key, "missing");
  return *it;
}

long integer(const json& v, const std::string& where, const std::string& field) {
  if (!v.is_number_integer()) fail(where, field, "expected an integer (got " + v.dump() + ")");
  return v.get<long>();
}

double number(const json& v, const std::string& where, const std::string& field) {
  if (!v.is_number()) fail(where, field, "expected a number (got " + v.dump() + ")");
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(where, field, "not finite");
  return x;
}

void read_population(const json& top, const std::string& where, OptimiseInit& init) {
  const long version = integer(member(top, "version", where, ""), where, "version");
  if (version != 1) fail(where, "version", "expected 1 (got " + std::to_string(version) + ")");
  const long level = integer(member(top, "level", where, ""), where, "level");
  if (level < 1 || level > 3) fail(where, "level", "expected 1, 2 or 3 (got " + std::to_string(level) + ")");
  init.level = static_cast<int>(level);
  const json& layout = member(top, "layout", where, "");
  if (!layout.is_object()) fail(where, "layout", "expected an object");
  if (level == 1) {
    init.max_links = static_cast<int>(integer(member(layout, "max_links", where, "layout"), where, "layout.max_links"));
    init.length_bits =
        static_cast<int>(integer(member(layout, "length_bits", where, "layout"), where, "layout.length_bits"));
    init.min_length_mm = number(member(layout, "min_length_mm", where, "layout"), where, "layout.min_length_mm");
    init.length_step_mm = number(member(layout, "length_step_mm", where, "layout"), where, "layout.length_step_mm");
  } else {
    const json& table = member(layout, "lengths_table", where, "layout");
    if (!table.is_array() || table.empty() || table.size() > kMaxIndividuals)
      fail(where, "layout.lengths_table", "expected a non-empty array of link-length lists");
    for (std::size_t i = 0; i < table.size(); ++i) {
      const std::string path = "layout.lengths_table[" + std::to_string(i) + "]";
      if (!table[i].is_array() || table[i].empty() || table[i].size() > 1000)
        fail(where, path, "expected a list of 1 to 1000 link lengths (mm)");
      std::vector<double> lengths;
      for (std::size_t k = 0; k < table[i].size(); ++k)
        lengths.push_back(number(table[i][k], where, path + "[" + std::to_string(k) + "]"));
      init.lengths_table.push_back(std::move(lengths));
    }
    const json& reals = member(layout, "reals", where, "layout");
    if (!reals.is_array() || reals.size() > 4096) fail(where, "layout.reals", "expected an array of gene specs");
    for (std::size_t i = 0; i < reals.size(); ++i) {
      const std::string path = "layout.reals[" + std::to_string(i) + "]";
      if (!reals[i].is_object()) fail(where, path, "expected an object");
      RealGeneSpec g;
      const json& name = member(reals[i], "name", where, path);
      const json& unit = member(reals[i], "unit", where, path);
      if (!name.is_string()) fail(where, path + ".name", "expected a string");
      if (!unit.is_string()) fail(where, path + ".unit", "expected a string");
      g.name = name.get<std::string>();
      g.unit = unit.get<std::string>();
      g.min = number(member(reals[i], "min", where, path), where, path + ".min");
      g.max = number(member(reals[i], "max", where, path), where, path + ".max");
      init.real_genes.push_back(std::move(g));
    }
  }
  const json& base = member(top, "base_design", where, "");
  if (!base.is_object()) fail(where, "base_design", "expected an object");
  init.base_design = parse_chain_design(base.dump(), where + ": base_design");

  const json& individuals = member(top, "individuals", where, "");
  if (!individuals.is_array() || individuals.empty())
    fail(where, "individuals", "expected a non-empty array");
  if (individuals.size() > kMaxIndividuals)
    fail(where, "individuals", "more than " + std::to_string(kMaxIndividuals) + " individuals");
  for (std::size_t i = 0; i < individuals.size(); ++i) {
    const std::string path = "individuals[" + std::to_string(i) + "]";
    if (!individuals[i].is_object()) fail(where, path, "expected an object");
    const json& g = member(individuals[i], "genome", where, path);
    if (!g.is_object()) fail(where, path + ".genome", "expected an object");
    Genome genome;
    const json& bits = member(g, "bits", where, path + ".genome");
    if (!bits.is_string()) fail(where, path + ".genome.bits", "expected a string of 0 and 1");
    const std::string& text = bits.get_ref<const std::string&>();
    genome.bits.reserve(text.size());
    for (std::size_t b = 0; b < text.size(); ++b) {
      if (text[b] != '0' && text[b] != '1')
        fail(where, path + ".genome.bits[" + std::to_string(b) + "]", "expected '0' or '1'");
      genome.bits.push_back(static_cast<std::uint8_t>(text[b] - '0'));
    }
    const json& ints = member(g, "integers", where, path + ".genome");
    if (!ints.is_array() || ints.size() > 64) fail(where, path + ".genome.integers", "expected an array (at most 64)");
    for (std::size_t k = 0; k < ints.size(); ++k)
      genome.integers.push_back(integer(ints[k], where, path + ".genome.integers[" + std::to_string(k) + "]"));
    if (const auto r = g.find("reals"); r != g.end()) {
      if (!r->is_array() || r->size() > 4096) fail(where, path + ".genome.reals", "expected an array (at most 4096)");
      for (std::size_t k = 0; k < r->size(); ++k)
        genome.reals.push_back(number((*r)[k], where, path + ".genome.reals[" + std::to_string(k) + "]"));
    }
    init.genomes.push_back(std::move(genome));
  }
}

}  // namespace

ChainDesign default_base_design() {
  ChainDesign d;
  d.name = "default";
  d.links.lengths_mm.assign(31, 6.0);
  return d;
}

OptimiseInit read_optimise_init(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string text = read_file_bytes(path, kMaxInitBytes);
  json top;
  try {
    top = json::parse(text);
  } catch (const json::parse_error& e) {
    fail(where, "json", std::string("not valid JSON: ") + e.what());
  }
  if (!top.is_object()) fail(where, "format", "expected a JSON object");
  const json& format = member(top, "format", where, "");
  if (!format.is_string()) fail(where, "format", "expected a string");
  OptimiseInit init;
  init.path = path;
  const std::string& f = format.get_ref<const std::string&>();
  if (f == kDesignFormat) {
    init.base_design = parse_chain_design(text, where);
    init.design_lengths_mm = init.base_design.links.lengths_mm;
  } else if (f == kPopulationFormat) {
    init.is_population = true;
    read_population(top, where, init);
  } else {
    fail(where, "format",
         std::string("expected \"") + kDesignFormat + "\" or \"" + kPopulationFormat + "\" (got \"" + f + "\")");
  }
  if (init.base_design.joints.axis_pattern != AxisPattern::AlternateXY)
    fail(where, init.is_population ? "base_design.joints.axis_pattern" : "joints.axis_pattern",
         "the optimiser needs \"alternate_xy\": the link count varies, an explicit axis list cannot follow it");
  return init;
}

std::vector<Genome> initial_genomes(const OptimiseInit& init, const Level1Objective& objective, int population) {
  std::vector<Genome> out;
  if (init.path.empty()) return out;
  const std::string where = init.path.string();
  if (init.is_population && init.level != 1)
    fail(where, "level",
         "a level-" + std::to_string(init.level) + " population cannot initialise level 1: inconsistent --init");
  if (!init.is_population) {
    out.push_back(objective.encode(init.design_lengths_mm, where));
    return out;
  }
  const Level1Settings& s = objective.settings();
  const auto mismatch = [&](const std::string& field, const std::string& got, const std::string& expected) {
    fail(where, "layout." + field, "is " + got + ", the run expects " + expected + ": inconsistent --init");
  };
  if (init.max_links != s.max_links) mismatch("max_links", std::to_string(init.max_links), std::to_string(s.max_links));
  if (init.length_bits != kLevel1LengthBits)
    mismatch("length_bits", std::to_string(init.length_bits), std::to_string(kLevel1LengthBits));
  if (std::abs(init.min_length_mm - s.min_length_mm) > 1e-9)
    mismatch("min_length_mm", std::to_string(init.min_length_mm), std::to_string(s.min_length_mm));
  if (std::abs(init.length_step_mm - s.length_step_mm) > 1e-9)
    mismatch("length_step_mm", std::to_string(init.length_step_mm), std::to_string(s.length_step_mm));
  for (std::size_t i = 0; i < init.genomes.size() && out.size() < static_cast<std::size_t>(population); ++i) {
    validate_genome(objective.layout(), init.genomes[i], where + ": individuals[" + std::to_string(i) + "]");
    out.push_back(init.genomes[i]);
  }
  return out;
}

std::string population_json_text(const Level1Objective& objective, const std::vector<Individual>& population,
                                 const ChainDesign& base_design, int generation, std::uint64_t seed) {
  const Level1Settings& s = objective.settings();
  ordered_json j;
  j["format"] = kPopulationFormat;
  j["version"] = 1;
  j["level"] = 1;
  j["generation"] = generation;
  j["seed"] = seed;
  j["layout"] = {{"max_links", s.max_links},
                 {"length_bits", kLevel1LengthBits},
                 {"min_length_mm", s.min_length_mm},
                 {"length_step_mm", s.length_step_mm}};
  j["base_design"] = ordered_json::parse(to_json_text(base_design));
  ordered_json individuals = ordered_json::array();
  for (const Individual& ind : population) {
    std::string bits(ind.genome.bits.size(), '0');
    for (std::size_t b = 0; b < bits.size(); ++b) bits[b] = ind.genome.bits[b] ? '1' : '0';
    const std::vector<double> lengths = objective.decode(ind.genome);
    individuals.push_back({{"f", ind.evaluation.fitness},
                           {"n_links", lengths.size()},
                           {"link_lengths_mm", lengths},
                           {"genome", {{"bits", bits}, {"integers", ind.genome.integers}, {"reals", ind.genome.reals}}}});
  }
  j["individuals"] = std::move(individuals);
  return j.dump(1) + "\n";
}

void write_population(const std::filesystem::path& path, const Level1Objective& objective,
                      const std::vector<Individual>& population, const ChainDesign& base_design, int generation,
                      std::uint64_t seed) {
  write_file_atomic(path, population_json_text(objective, population, base_design, generation, seed));
}

}  // namespace endoproto
