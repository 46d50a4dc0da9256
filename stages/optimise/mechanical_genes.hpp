// The genes of the mechanical levels (2 and 3), decoded into a ChainDesign that endoproto-simulate
// takes as it is. The layout (genome.hpp) is the same at both levels, so that level 3 starts from
// level 2's last generation:
//  - one integer gene "lengths": an index into the distinct link-length lists of level 1's last
//    generation, best first (the mechanical levels refine the geometry, they do not redo it);
//  - eight real genes shared by every joint (one spring type, one sheath, one servo tuning):
//    sma.wire_diameter_mm 0.10-0.25, sma.coil_diameter_mm 0.6-1.4, sma.active_coils 4-20,
//    sma.lever_arm_mm 0.5-1.4 (mm, within a 3 mm link), joints.stiffness_Nmm_per_rad 0.1-2.0,
//    joints.damping_Nmms_per_rad 0.002-0.05, controller.kp_W_per_rad 0.5-20,
//    controller.ki_W_per_rad_s 0-40. Each range holds the ChainDesign default, so the base design
//    with default actuators is a genome (the reference every mechanical level is compared with).
// Every other field comes from the base design: it describes the patient, the material or the
// driver, not a choice of the optimiser.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "formats/chain_design.hpp"
#include "stages/optimise/genome.hpp"

namespace endoproto {

// The link-length lists the "lengths" gene indexes, best first; each list base first (as in a
// ChainDesign).
struct LengthsTable {
  std::vector<std::vector<double>> lengths_mm;
  int size() const { return static_cast<int>(lengths_mm.size()); }
};

// The real genes in genome order (names are ChainDesign JSON paths).
const std::vector<RealGeneSpec>& mechanical_real_genes();

// The layout for a table of `table_size` >= 1 length lists.
GenomeLayout mechanical_layout(int table_size);

// The base design with the genome's lengths and parameters. The genome must be valid for
// mechanical_layout(table.size()).
ChainDesign decode_mechanical(const ChainDesign& base, const LengthsTable& table, const Genome& genome);

// The genome of the base design's own parameters with lengths index `lengths_index`. Throws
// FormatError(where, "<JSON path>", ...) when a parameter of the base design lies outside its
// gene's range (the mechanical levels cannot express it).
Genome encode_mechanical(const ChainDesign& base, int lengths_index, int table_size, std::string_view where);

// The table with duplicates removed, order kept. Throws FormatError(where, "lengths", ...) when
// it is empty or a list is empty.
LengthsTable distinct_lengths(const std::vector<std::vector<double>>& lists, std::string_view where);

}  // namespace endoproto
