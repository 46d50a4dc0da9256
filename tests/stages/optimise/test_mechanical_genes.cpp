// The mechanical levels' genes: a genome is a ChainDesign (decode), the base design's own values
// are a genome (encode), every corner of the gene box is a design the simulator accepts, and a
// value the genes cannot express is refused naming its JSON path.
#include <gtest/gtest.h>

#include <string>

#include "formats/error.hpp"
#include "stages/optimise/mechanical_genes.hpp"
#include "stages/simulate/model_from_design.hpp"

using namespace endoproto;

namespace {

ChainDesign base_with(std::vector<double> lengths) {
  ChainDesign d;
  d.links.lengths_mm = std::move(lengths);
  return d;
}

}  // namespace

TEST(MechanicalGenes, TheDefaultDesignIsAGenomeAndDecodesBackToItself) {
  // Truth: decode(encode(d)) == d, field by field (operator== over the whole design).
  const ChainDesign base = base_with({8, 8, 6, 6});
  const LengthsTable table = distinct_lengths({{8, 8, 6, 6}, {10, 6, 6}}, "test");
  const Genome g = encode_mechanical(base, 0, table.size(), "test");
  EXPECT_EQ(decode_mechanical(base, table, g), base);
  // The lengths gene picks a table entry; every other field stays the base's.
  Genome other = g;
  other.integers[0] = 1;
  ChainDesign expected = base;
  expected.links.lengths_mm = {10, 6, 6};
  EXPECT_EQ(decode_mechanical(base, table, other), expected);
}

TEST(MechanicalGenes, EachGeneSetsItsNamedField) {
  // Truth: the field named by the gene (a ChainDesign JSON path) takes the gene's value and no
  // other field changes.
  const ChainDesign base = base_with({6, 6, 6});
  const LengthsTable table = distinct_lengths({{6, 6, 6}}, "test");
  const auto& genes = mechanical_real_genes();
  ASSERT_EQ(genes.size(), 8u);
  const Genome ref = encode_mechanical(base, 0, 1, "test");
  for (std::size_t i = 0; i < genes.size(); ++i) {
    Genome g = ref;
    g.reals[i] = 0.5 * (genes[i].min + genes[i].max) + 0.01 * (genes[i].max - genes[i].min);
    ChainDesign d = decode_mechanical(base, table, g);
    const double v = g.reals[i];
    ChainDesign expected = base;
    const std::string& n = genes[i].name;
    if (n == "sma.wire_diameter_mm") expected.sma.wire_diameter_mm = v;
    else if (n == "sma.coil_diameter_mm") expected.sma.coil_diameter_mm = v;
    else if (n == "sma.active_coils") expected.sma.active_coils = v;
    else if (n == "sma.lever_arm_mm") expected.sma.lever_arm_mm = v;
    else if (n == "joints.stiffness_Nmm_per_rad") expected.joints.stiffness_Nmm_per_rad = v;
    else if (n == "joints.damping_Nmms_per_rad") expected.joints.damping_Nmms_per_rad = v;
    else if (n == "controller.kp_W_per_rad") expected.controller.kp_W_per_rad = v;
    else if (n == "controller.ki_W_per_rad_s") expected.controller.ki_W_per_rad_s = v;
    else ADD_FAILURE() << "unexpected gene " << n;
    EXPECT_EQ(d, expected) << n;
  }
}

TEST(MechanicalGenes, EveryCornerOfTheGeneBoxIsAValidDesign) {
  // Truth: validate_chain_design and model_from_design accept all 2^8 corners (the ranges are
  // chosen so that any combination is a physical design: coil above wire, springs never slack
  // within the stop).
  const ChainDesign base = base_with({4, 18, 10});
  const LengthsTable table = distinct_lengths({{4, 18, 10}}, "test");
  const auto& genes = mechanical_real_genes();
  Genome g = encode_mechanical(base, 0, 1, "test");
  for (unsigned corner = 0; corner < (1u << genes.size()); ++corner) {
    for (std::size_t i = 0; i < genes.size(); ++i) g.reals[i] = (corner >> i) & 1u ? genes[i].max : genes[i].min;
    const ChainDesign d = decode_mechanical(base, table, g);
    EXPECT_NO_THROW(validate_chain_design(d, "corner")) << corner;
    EXPECT_NO_THROW(sim::model_from_design(d, "corner")) << corner;
    // Within the stop the springs keep a positive extension: prestrain > lever arm * limit.
    EXPECT_GT(d.sma.prestrain_mm, d.sma.lever_arm_mm * d.joints.limit_deg * 3.14159265358979 / 180.0) << corner;
    EXPECT_GT(d.sma.coil_diameter_mm, d.sma.wire_diameter_mm) << corner;
  }
}

TEST(MechanicalGenes, AValueOutsideItsRangeIsRefusedByName) {
  ChainDesign base = base_with({6, 6});
  base.sma.lever_arm_mm = 1.45;  // above the 1.4 mm the genes reach
  try {
    encode_mechanical(base, 0, 1, "base.json");
    FAIL() << "no error";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("base.json: sma.lever_arm_mm: 1.45 mm lies outside"), std::string::npos)
        << e.what();
  }
}

TEST(MechanicalGenes, TheLengthsTableKeepsTheFirstOfEachChainInOrder) {
  const LengthsTable t = distinct_lengths({{6, 4}, {8}, {6, 4}, {4, 6}, {8}}, "test");
  ASSERT_EQ(t.size(), 3);
  EXPECT_EQ(t.lengths_mm[0], (std::vector<double>{6, 4}));
  EXPECT_EQ(t.lengths_mm[1], (std::vector<double>{8}));
  EXPECT_EQ(t.lengths_mm[2], (std::vector<double>{4, 6}));
  EXPECT_THROW(distinct_lengths({}, "test"), FormatError);
  EXPECT_THROW(distinct_lengths({{6}, {}}, "test"), FormatError);
  EXPECT_EQ(mechanical_layout(3).integers.at(0).max, 2);
}
