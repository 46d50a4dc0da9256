// The genes of the mechanical levels (2 and 3): which link lengths, and the actuator and joint
// parameters that the simulator sees, decoded into a ChainDesign that endoproto-simulate takes as
// it is.
//
// Genome (genome.hpp layout), the same at levels 2 and 3 so that level 3 starts from level 2's
// last generation:
//  - one integer gene "lengths" in [0, M-1]: an index into the lengths table, the M distinct
//    link-length lists of level 1's last generation, best first. Level 2 keeps level 1's lengths
//    (the paper's levels refine, they do not redo the geometry); selecting among level 1's
//    survivors lets the dynamics prefer a slightly different chain. A mutation moves the index
//    by one or two places, to a chain of similar level-1 quality.
//  - eight real genes, shared by every joint of the chain (the chain is one product: one spring
//    type, one sheath, one servo tuning). Ranges, and why they bound what they bound:
//      sma.wire_diameter_mm      0.10 - 0.25   Flexinol sizes that still coil inside a 3 mm link;
//                                              force grows as d^4, cooling time as d
//      sma.coil_diameter_mm      0.6 - 1.4     two springs side by side in a 3 mm link; always
//                                              above the thickest wire (spring index >= 2.4)
//      sma.active_coils          4 - 20        softer (more coils) or stiffer springs
//      sma.lever_arm_mm          0.5 - 1.4     inside the 1.5 mm link radius; with the default
//                                              1 mm prestrain a spring never shortens past its
//                                              memorised length within a 30 degree stop
//                                              (1.4 x 0.52 rad = 0.73 mm)
//      joints.stiffness_Nmm_per_rad  0.1 - 2.0 sheath bending stiffness (default 0.5)
//      joints.damping_Nmms_per_rad   0.002 - 0.05  sheath damping (default 0.01): time constants
//                                              damping / stiffness from 1 ms to 0.5 s
//      controller.kp_W_per_rad   0.5 - 20      servo gain (default 5)
//      controller.ki_W_per_rad_s 0 - 40        integral gain (default 10)
//    Each range holds the ChainDesign default, so the base design with default actuators is a
//    genome of the layout (the reference every mechanical level is compared with).
// Every other field (link diameter and material, SMA material, thermal environment, power limit,
// contact, insertion drive) comes from the base design unchanged: they describe the patient, the
// material or the driver, not the choices the optimiser makes.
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
