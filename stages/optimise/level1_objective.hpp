// Level 1 of the optimisation: geometric (Dumont, Kuhl, Bidaud, ISR 2002, section 2.3.4,
// equations 1 and 2). A candidate is a chain of link lengths; it is pushed kinematically along
// the trajectory (trajectory_follower.hpp) and scored by
//     f = good * i * exp(-k * dist),   good = (2 / pi) * (pi - arctan(k * (n_links - n_max)))
// with i the highest trajectory point index reached by the head (saturated at the target's), and
// dist the sum over the progression of the gaps between the chain and the trajectory.
//
// Genome (genome.hpp layout): one integer gene n_links in [1, max_links], then max_links bit
// genes of 3 bits, each a length code (4 + 2 c mm, c in 0..7: 4 to 18 mm by 2 mm, the paper's
// range) stored as a reflected Gray code, so that the commonest mutation, one bit flip, often
// moves a length by a single 2 mm step. Gene 0 is the head's link, gene n_links - 1 the base's:
// a change of the count adds or removes links at the base, which enters the duct last, so a
// chain that grows keeps the tip that already follows the trajectory. Only the first n_links
// genes are expressed; the others are kept, so a chain that regrows gets back lengths evolved
// earlier.
// A count gene rather than a 'used' bit per link: with per-link bits, the link count of random
// and mutated genomes is binomial around max_links / 2, and used bits scattered along the genome
// make a chain's links depend on which bits happen to be set rather than on their place.
//
// Constants, chosen on the aorta's two iliac branches and on 3D phantom curves (a helix and a
// 3D S-curve, tests/stages/optimise), and why:
//  - The gap is the largest distance of the chain to the trajectory at each placement and dist
//    its sum over 10 progression steps to the target (trajectory_follower.hpp): a chain whose
//    gap stays at g mm has dist = 10 g.
//  - k = 0.01, one constant in both terms as in the paper's equations. With i growing linearly
//    and exp(-k dist) shrinking as the chain advances, stopping short of the target pays as soon
//    as the gap exceeds 1 / (10 k) = 10 mm: so any chain that follows within a few mm is pushed
//    to the target (larger k, 0.02 and up, made the best designs stop short of the phantoms'
//    targets). Past the target (i saturated), a 1 mm smaller gap all along is worth
//    exp(0.1) = +10 %, which is what makes links shorten where the duct bends.
//  - n_max = 30, the size of the paper's optimised design: good = 2 there. With k = 0.01 good is
//    almost linear, about -0.3 % per link, so the count is set by the reach and the follow-up,
//    and a link that never enters the duct is still not free.
// The trivial design (all 4 mm, the closest follower) does not win: on the aorta the best designs
// have 8 to 11 links of 4 to 18 mm, the long ones at the base (which enters last) and where the
// duct is straight; see scripts/bench-optimise for 30-seed figures.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "stages/optimise/objective.hpp"
#include "stages/optimise/trajectory_follower.hpp"

namespace endoproto {

struct Level1Settings {
  int max_links = 40;            // the genome's capacity, in [1, 1000]
  double min_length_mm = 4.0;    // length of code 0
  double length_step_mm = 2.0;   // between consecutive codes; 3 bits give 8 lengths
  double k = 0.01;               // the paper's k, in both good and exp(-k dist)
  double n_max = 30.0;           // link count at which good = 2
  FollowSettings follow;         // insertion step, joint limit (the base design's limit_deg)
};

constexpr int kLevel1LengthBits = 3;

// Equation 2: 3 for n << n_max, 2 at n = n_max, towards 1 for n >> n_max.
double good_factor(double n_links, double n_max, double k);

// The figures of one evaluation, in Evaluation::figures order.
struct Level1Figures {
  double f = 0.0;
  int n_links = 0;
  double total_length_mm = 0.0;
  int reached_index = 0, target_index = 0;
  double dist = 0.0, max_distance_mm = 0.0, mean_distance_mm = 0.0, good = 0.0;
  std::vector<double> link_lengths_mm;
};

class Level1Objective : public Objective {
 public:
  // Throws std::invalid_argument naming a bad setting, and FormatError(trajectory.where,
  // "target", ...) when the target lies farther along the trajectory than the longest chain the
  // genome can express (max_links x the longest length) can reach.
  Level1Objective(Trajectory trajectory, const Level1Settings& settings);

  const GenomeLayout& layout() const override { return layout_; }
  // Figures: n_links, total_length_mm, reached_index, target_index, dist, max_distance_mm,
  // mean_distance_mm (NaN: evaluations skip it, figures() computes it), good.
  std::vector<std::string> figure_names() const override;
  Evaluation evaluate(const Genome& genome, const EvaluationContext& context) const override;
  // Phenotype distance: over max(n_a, n_b) link positions, a missing link counts 1 and two
  // lengths |a - b| / (longest - shortest); divided by max_links.
  double distance(const Genome& a, const Genome& b) const override;

  std::vector<double> decode(const Genome& genome) const;
  // The genome expressing these lengths (unexpressed genes at code 0). Throws
  // FormatError(where, "links.lengths_mm...", ...) when a length is not on the genome's grid or
  // there are more than max_links.
  Genome encode(std::span<const double> lengths_mm, std::string_view where) const;
  Level1Figures figures(const Genome& genome, const Evaluation& evaluation) const;

  double longest_length_mm() const;
  const Level1Settings& settings() const { return settings_; }
  const TrajectoryFollower& follower() const { return follower_; }

 private:
  Level1Settings settings_;
  GenomeLayout layout_;
  TrajectoryFollower follower_;
};

}  // namespace endoproto
