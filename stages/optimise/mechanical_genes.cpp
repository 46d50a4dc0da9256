#include "stages/optimise/mechanical_genes.hpp"

#include <algorithm>
#include <sstream>

#include "formats/error.hpp"

namespace endoproto {

namespace {

// One accessor per real gene, in mechanical_real_genes() order.
double* field(ChainDesign& d, std::size_t gene) {
  switch (gene) {
    case 0: return &d.sma.wire_diameter_mm;
    case 1: return &d.sma.coil_diameter_mm;
    case 2: return &d.sma.active_coils;
    case 3: return &d.sma.lever_arm_mm;
    case 4: return &d.joints.stiffness_Nmm_per_rad;
    case 5: return &d.joints.damping_Nmms_per_rad;
    case 6: return &d.controller.kp_W_per_rad;
    case 7: return &d.controller.ki_W_per_rad_s;
    default: return nullptr;
  }
}

}  // namespace

const std::vector<RealGeneSpec>& mechanical_real_genes() {
  static const std::vector<RealGeneSpec> genes = {
      {"sma.wire_diameter_mm", "mm", 0.10, 0.25},
      {"sma.coil_diameter_mm", "mm", 0.6, 1.4},
      {"sma.active_coils", "turns", 4.0, 20.0},
      {"sma.lever_arm_mm", "mm", 0.5, 1.4},
      {"joints.stiffness_Nmm_per_rad", "N mm/rad", 0.1, 2.0},
      {"joints.damping_Nmms_per_rad", "N mm s/rad", 0.002, 0.05},
      {"controller.kp_W_per_rad", "W/rad", 0.5, 20.0},
      {"controller.ki_W_per_rad_s", "W/(rad s)", 0.0, 40.0},
  };
  return genes;
}

GenomeLayout mechanical_layout(int table_size) {
  GenomeLayout l;
  l.integers = {{"lengths", 0, std::max(0, table_size - 1)}};
  l.reals = mechanical_real_genes();
  return l;
}

ChainDesign decode_mechanical(const ChainDesign& base, const LengthsTable& table, const Genome& g) {
  ChainDesign d = base;
  const long index = std::clamp<long>(g.integers.at(0), 0, table.size() - 1);
  d.links.lengths_mm = table.lengths_mm.at(static_cast<std::size_t>(index));
  const auto& genes = mechanical_real_genes();
  for (std::size_t i = 0; i < genes.size(); ++i) *field(d, i) = g.reals.at(i);
  return d;
}

Genome encode_mechanical(const ChainDesign& base, int lengths_index, int table_size, std::string_view where) {
  Genome g;
  g.integers = {lengths_index};
  ChainDesign copy = base;
  const auto& genes = mechanical_real_genes();
  for (std::size_t i = 0; i < genes.size(); ++i) {
    const double v = *field(copy, i);
    if (!(v >= genes[i].min && v <= genes[i].max)) {
      std::ostringstream s;
      s << v << " " << genes[i].unit << " lies outside the mechanical levels' range [" << genes[i].min << ", "
        << genes[i].max << "]";
      fail(where, genes[i].name, s.str());
    }
    g.reals.push_back(v);
  }
  validate_genome(mechanical_layout(table_size), g, where);
  return g;
}

LengthsTable distinct_lengths(const std::vector<std::vector<double>>& lists, std::string_view where) {
  LengthsTable t;
  for (std::size_t i = 0; i < lists.size(); ++i) {
    if (lists[i].empty()) fail(where, "lengths[" + std::to_string(i) + "]", "a chain needs at least one link");
    if (std::find(t.lengths_mm.begin(), t.lengths_mm.end(), lists[i]) == t.lengths_mm.end())
      t.lengths_mm.push_back(lists[i]);
  }
  if (t.lengths_mm.empty()) fail(where, "lengths", "no link lengths to start from");
  return t;
}

}  // namespace endoproto
